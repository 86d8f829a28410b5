"""The experiment registry: what the job runs and how many impacts it plans (no ROS graph)."""

from __future__ import annotations

import pytest

from impact_bringup.job import experiments
from impact_bringup.job.experiments import EXPERIMENTS, REGISTRY, JobConfig, experiment


def test_the_job_runs_every_registered_experiment_by_default() -> None:
    assert JobConfig().experiments == EXPERIMENTS == tuple(REGISTRY)
    names = "fig4 fig5 fig6 fig78 planner stability other_gate safe_speed"
    assert set(EXPERIMENTS) == set(names.split())


def test_planned_impacts_follow_the_configuration() -> None:
    config = JobConfig(experiments=("fig4", "fig5", "fig78"), fig4_h1=(0.0, 1.0, 2.0))
    assert config.planned_impacts() == 3 + len(config.h2_values) + 2 * config.sweep_points
    fig6 = JobConfig(experiments=("fig6",), h1_values=(0.0, 1.0), fig6_limit_fractions=(0.9,))
    assert fig6.planned_impacts() == 3


def test_a_registered_experiment_is_counted_and_a_name_is_taken_once() -> None:
    @experiment("extra_for_test", lambda c: 7)
    def extra(runner):  # pragma: no cover - never run here
        return []

    try:
        assert REGISTRY["extra_for_test"] is extra
        assert JobConfig(experiments=("extra_for_test", "stability")).planned_impacts() == 8
        with pytest.raises(ValueError, match="registered twice"):
            experiment("extra_for_test", lambda c: 1)(lambda runner: [])
        assert REGISTRY["extra_for_test"] is extra
    finally:
        del REGISTRY["extra_for_test"]
    assert "extra_for_test" not in experiments.EXPERIMENTS


def test_delay_report_plans_for_the_gate() -> None:
    """The delay report on the paper arm at 1 ms: the gate always costs penetration, and each
    least-penetration plan is the best posture for the gate it was planned for."""
    from impact_bringup.study.delay_report import delay_rows, markdown

    rows = {r.plan: r for r in delay_rows("paper_3r", (1e-3,))}
    assert set(rows) == {"a_x", "least (always)", "least (on_contact)"}
    assert all(r.on_contact > r.always for r in rows.values())
    assert rows["least (always)"].always <= rows["a_x"].always
    assert rows["least (on_contact)"].on_contact <= rows["least (always)"].on_contact
    assert rows["least (on_contact)"].on_contact < rows["a_x"].on_contact
    assert "| paper_3r | 1 ms | a_x |" in markdown(list(rows.values()))
