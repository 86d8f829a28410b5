"""Other arms' main jobs end to end, reduced: the Panda's table scenario and the planar 4R.

Each runs ``python -m impact_bringup.job --robot ...`` (the code path of ``make run``) with a
few impacts through the same graph as the paper arm's (:mod:`test_main_job`), then checks the
summary, the CSVs and the figures, and decodes the recording with Foxglove's own readers: its
/tf, composed by a tf consumer of our own, puts the tip frame where /impact_sim/contact says the
tip is.
"""

from __future__ import annotations

import csv
import json
import subprocess
from pathlib import Path

import pytest

from impact_common.testing import domain_env

SCENE_TOPICS = {"/robot_description", "/tf_static", "/tf", "/impact_sim/markers"}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def reduced_arm_job(tmp_path, job_command):
    """``run(robot, domain_offset, *options)``: another arm's job, reduced (2 sweep points,
    60 ms windows); its run folder."""

    def run(robot: str, domain_offset: int, *options: str) -> Path:
        proc = subprocess.run(
            job_command(tmp_path, "--robot", robot, "--sweep-points", "2", "--duration", "0.06",
                        *options),
            capture_output=True, text=True, timeout=600, env=domain_env(domain_offset),
        )  # fmt: skip
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        (run_dir,) = list(tmp_path.iterdir())
        return run_dir

    return run


def test_panda_job_completes_and_reduces_the_penetration(
    reduced_arm_job, foxglove_read, tf_oracle
):
    """The Panda's table scenario (issues 16, 23), reduced: the job runs the paper arm's
    experiments through the same graph, its CSVs have one value per column, the planner's
    configurations penetrate less than the nominal one, the linear model predicts every
    impact within 0.5 %, and the stability limit is where the held loop's
    spectral radius crosses 1 (stable below, growing beyond)."""
    run_dir = reduced_arm_job(
        # 0.1 s windows: under gravity the compensation takes part of the wrist's limits, and
        # the loop beyond the stability limit, saturated sooner, grows past 0.5 only after 60 ms
        "panda", 14, "--experiments", "fig6,planner,stability,other_gate,safe_speed", "--h1", "0,1",
        "--duration", "0.1"
    )
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is True
    runs = [r for runs in summary["experiments"].values() for r in runs]
    for run in runs:  # every impact, saturated and beyond the stability limit ones included
        linear = run["predicted_linear"]["peak_penetration"]
        assert abs(linear / run["measured"]["peak_penetration"] - 1) < 0.005, run["name"]
    (beyond,) = summary["experiments"]["stability"]
    assert beyond["radius_below"] < 1.0 < beyond["radius_above"]
    assert {r["name"] for r in summary["experiments"]["fig6"]} >= {"fig6_h1_0", "fig6_h1_1"}
    verdicts = {c["claim"]: c["verdict"] for c in summary["claims"]}
    (stable,) = [v for k, v in verdicts.items() if "sampled loop is stable" in k]
    assert stable == "held"
    assert any("the nominal configuration" in k for k in verdicts)
    # the controller's default gate and the safe approach speed, through the same graph
    (gate,) = [v for k, v in verdicts.items() if "`on_contact` gate" in k]
    (speed,) = [v for k, v in verdicts.items() if "max_approach_speed for F_max" in k]
    assert gate == "held" and speed == "held"
    assert len(summary["experiments"]["other_gate"]) == 3
    assert summary["experiments"]["safe_speed"], "no safe-speed impact ran"
    planner = {r["name"]: r for r in summary["experiments"]["planner"]}
    # a four-dimensional self-motion: a neighbour each way along each null-space direction
    assert sum(name.startswith("planner_neighbour") for name in planner) == 8
    nominal = planner["planner_paper_configuration"]["measured"]["peak_penetration"]
    for name in ("planner_a_x_optimum", "planner_peak_penetration_optimum"):
        run = planner[name]
        assert len(run["q_deg"]) == 7
        assert 0 < run["measured"]["peak_penetration"] < nominal, name
    with open(planner["planner_a_x_optimum"]["csv"], newline="") as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], rows[1:]
    assert "tip_z" in header and "q7" in header
    assert body and all(len(row) == len(header) for row in body)
    assert (run_dir / "figures" / "fig6_penetration_vs_h1.png").read_bytes().startswith(PNG_MAGIC)
    # the 3-D scene of a spatial arm: /tf, /tf_static and the markers, as Foxglove reads them
    messages, counts = foxglove_read(
        run_dir / "recording.mcap", ("/tf", "/tf_static", "/impact_sim/contact")
    )
    assert counts == summary["recording"]["messages"]
    assert set(counts) >= SCENE_TOPICS
    tf_oracle(messages, "panda")


def test_planar_4r_recording_shows_the_arm(reduced_arm_job, foxglove_read, read_mcap, tf_oracle):
    """Issue 24 for the planar 4R arm: its reduced job's recording, read by both decoders (a
    few impacts in different postures: Fig. 4 at the nominal one, the planner's answers and
    their neighbours on the self-motion)."""
    run_dir = reduced_arm_job(
        "planar_4r", 15, "--experiments", "fig4,planner", "--fig4-h1", "5"
    )
    messages, _metadata = read_mcap(run_dir / "recording.mcap")
    assert {topic for topic, _t, _m in messages} >= SCENE_TOPICS
    checked, _worst = tf_oracle(messages, "planar_4r")
    assert checked == sum(1 for topic, _t, _m in messages if topic == "/impact_sim/markers")
    messages, _counts = foxglove_read(
        run_dir / "recording.mcap", ("/tf", "/tf_static", "/impact_sim/contact")
    )
    tf_oracle(messages, "planar_4r")
