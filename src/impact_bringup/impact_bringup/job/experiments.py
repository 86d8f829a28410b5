"""The paper's experiments (Section 5), each a registered :class:`Experiment`, for any arm.

- ``fig4``: tip position vs time for several h1 at the baseline configuration (the paper's
  θ = (60°, −60°, −60°); Figure 4);
- ``fig5``: peak penetration vs h2 at small h1 (Figure 5);
- ``fig6``: peak penetration vs h1 (Figure 6);
- ``fig78``: peak penetration vs k_x/m_x and vs a_x over the self-motion of the contact point,
  along the planner's sweep (both elbow branches of the paper's arm; Figures 7 and 8), each
  beside the 1-D model's and the linear model's predictions;
- ``planner``: the planner's a_x-optimal configuration against the baseline configuration,
  and its least-penetration configuration (the sampled linear model) checked by simulating it,
  its neighbours on the self-motion and the best sample of its sweep;
- ``stability``: one impact just beyond the stability limit of the sampled (1 kHz) loop;
- ``safe_speed``: the fastest approach a force limit allows, planned and at the baseline,
  simulated at that speed and 5 % faster (issue 35);
- ``other_gate``: the controller's other gate (``on_contact``, the controller's default, when
  the job runs ``always``): the a_x and least-penetration plans for it and the baseline, each
  predicted for that gate (its detection delay: the first period in the wall undamped).

An experiment is a function of the :class:`~impact_bringup.job.runner.ExperimentRunner` (which
runs, measures and predicts one impact at a time) registered with :func:`experiment` together
with how many impacts it plans for a :class:`JobConfig`. Adding one is that function alone; the
names of its runs that other modules read (:mod:`impact_bringup.job.claims`) are constants here.
No experiment knows which arm runs: the baseline, the sweep, the neighbours on the self-motion
and the stability limit come from the runner, the planner and :mod:`impact_dynamics`; an h1
beyond the stability limit at a configuration is skipped with the reason (except in
``stability``, which runs one on purpose).
"""

from __future__ import annotations

import math
import time

import numpy as np

from impact_bringup.job.config import JobConfig
from impact_bringup.job.impact_run import ImpactRun, SkippedImpact
from impact_bringup.job.registry import REGISTRY, Experiment, experiment
from impact_bringup.job.runner import ExperimentRunner
from impact_dynamics.planning.contact_configuration import self_motion_neighbours

#: The experiments' names: the keys of their runs in the results and in summary.json.
FIG4, FIG5, FIG6, FIG78, PLANNER, STABILITY = (  # and OTHER_GATE, below
    "fig4",
    "fig5",
    "fig6",
    "fig78",
    "planner",
    "stability",
)
#: The planner experiment's criteria, and the names of its runs at the baseline configuration,
#: at the neighbours of its least-penetration answer on the self-motion (the prefix) and at the
#: best sample of its sweep.
PLANNER_CRITERIA = ("a_x", "peak_penetration")
PAPER_CONFIGURATION = "planner_paper_configuration"
NEIGHBOUR = "planner_neighbour"
SWEEP_BEST = "planner_sweep_best"
#: Neighbours the planner experiment plans for (one null-space direction: the paper arm's);
#: an arm with a self-motion of r dimensions runs 2r (the runner's total follows).
PLANNED_NEIGHBOURS = 2


def optimum_name(criterion: str) -> str:
    """The name of the planner experiment's run at the optimum of ``criterion``."""
    return f"planner_{criterion}_optimum"


def neighbour_name(direction: int, sign: int) -> str:
    """The planner experiment's run a step along ``sign`` × null-space direction ``direction``
    (1, 2, …) from its least-penetration answer: ``planner_neighbour_minus`` / ``_plus`` for
    the first, ``planner_neighbour_2_minus`` … for the others."""
    side = "minus" if sign < 0 else "plus"
    return f"{NEIGHBOUR}_{side}" if direction == 1 else f"{NEIGHBOUR}_{direction}_{side}"


def branch_tag(branch: int) -> str:
    """The part of a Fig. 7/8 run's name that says its self-motion branch: ``b+`` / ``b-``
    for the elbow branches of a traced self-motion, ``s`` for a searched one (branch 0)."""
    return "s" if branch == 0 else f"b{'+' if branch > 0 else '-'}"


@experiment(FIG4, lambda c: len(c.fig4_h1))
def fig4(runner: ExperimentRunner) -> list[ImpactRun]:
    """Tip motion vs time for several h1 (Figure 4)."""
    return [
        runner.run_impact(f"fig4_h1_{h1:g}", FIG4, runner.baseline(), h1, 1.0)
        for h1 in runner.config.fig4_h1
    ]


@experiment(FIG5, lambda c: len(c.h2_values))
def fig5(runner: ExperimentRunner) -> list[ImpactRun]:
    """Peak penetration vs h2 at h1 = fig5_h1 (Figure 5)."""
    h1 = runner.config.fig5_h1
    return [
        runner.run_impact(f"fig5_h2_{h2:g}", FIG5, runner.baseline(), h1, h2)
        for h2 in runner.config.h2_values
    ]


@experiment(FIG6, lambda c: len(c.h1_values) + len(c.fig6_limit_fractions))
def fig6(runner: ExperimentRunner) -> list[ImpactRun]:
    """Peak penetration vs h1 at h2 = fig6_h2 (Figure 6)."""
    h2 = runner.config.fig6_h2
    runs = [
        runner.run_impact(f"fig6_h1_{h1:g}", FIG6, runner.baseline(), h1, h2)
        for h1 in runner.config.h1_values
    ]
    # extended up to the stability limit of the sampled loop (not beyond: see `stability`)
    limit = runner.predict.stability_limit(runner.baseline(), h2).h1_limit
    for fraction in runner.config.fig6_limit_fractions if math.isfinite(limit) else ():
        h1 = round(fraction * limit, 2)
        runs.append(
            runner.run_impact(
                f"fig6_h1_{h1:g}",
                FIG6,
                runner.baseline(),
                h1,
                h2,
                h1_limit=limit,
                limit_fraction=fraction,
            )
        )
    return runs


@experiment(FIG78, lambda c: 2 * c.sweep_points)
def fig78(runner: ExperimentRunner) -> list[ImpactRun | None]:
    """Impacts along the self-motion of the contact point (Figures 7, 8): 2 × sweep_points
    configurations of the planner's sweep, shared evenly by its branches, spread evenly along
    each branch in the sweep's order (the angle φ of a traced self-motion, a_x of a searched
    one)."""
    answer = runner.client.plan(runner.plan_request(sweep=True))
    configurations = np.asarray(answer.sweep_configurations).reshape(-1, runner.arm.n)
    link = np.asarray(answer.sweep_link_angle)
    branch = np.asarray(answer.sweep_branch, dtype=int)
    branches = list(dict.fromkeys(branch.tolist()))  # in the sweep's order
    per_branch = 2 * runner.config.sweep_points // max(len(branches), 1)
    runs: list[ImpactRun | None] = []
    for b in branches:
        samples = np.flatnonzero(branch == b)
        picks = np.unique(np.linspace(0, samples.size - 1, per_branch).round().astype(int))
        for i, k in enumerate(samples[picks]):
            runs.append(
                runner.run_impact(
                    f"fig78_{branch_tag(b)}{i:02d}",
                    FIG78,
                    configurations[k],
                    1.0,
                    1.0,
                    branch=b,
                    link_angle=float(link[k]),
                )
            )
    # Count what was not sampled (fewer samples than asked) so progress totals stay right.
    runner.total -= 2 * runner.config.sweep_points - len(runs)
    return runs


@experiment(PLANNER, lambda c: len(PLANNER_CRITERIA) + 1 + PLANNED_NEIGHBOURS + 1)
def planner(runner: ExperimentRunner) -> list[ImpactRun]:
    """The planner's a_x-optimal configuration (the paper's criterion) and its
    peak-penetration-optimal one (the sampled linear model) against the baseline
    configuration."""
    runs = []
    for criterion in PLANNER_CRITERIA:
        answer = runner.client.plan(runner.plan_request(criterion))
        runs.append(
            runner.run_impact(
                optimum_name(criterion),
                PLANNER,
                np.asarray(answer.configuration.position),
                1.0,
                1.0,
                planner_answer={
                    "criterion": criterion,
                    "branch": int(answer.branch),
                    "link_angle": answer.link_angle,
                    "wall_angle": answer.wall_angle,
                    "a_x": answer.a_x,
                    "effective_mass": answer.effective_mass,
                    "predicted_peak_penetration": answer.predicted_peak_penetration,
                    "predicted_linear_peak_penetration": (answer.predicted_linear_peak_penetration),
                    "h1_stable_limit": answer.h1_stable_limit,
                    "stability_margin": answer.stability_margin,
                },
            )
        )
    runs.append(runner.run_impact(PAPER_CONFIGURATION, PLANNER, runner.baseline(), 1.0, 1.0))
    runs.extend(_planner_check(runner))
    return runs


def _planner_check(runner: ExperimentRunner) -> list[ImpactRun | None]:
    """The least-penetration answer's neighbours on the self-motion (a step along ± each
    null-space direction, back on the contact point) and the best sample of the planner's own
    sweep, simulated: the answer should penetrate least."""
    answer = runner.client.plan(runner.plan_request("peak_penetration", sweep=True))
    point = np.asarray(runner.config.wall_point, dtype=float)
    neighbours = self_motion_neighbours(
        runner.arm,
        np.asarray(answer.configuration.position),
        point,
        runner.config.planner_neighbour_step,
    )
    runner.total += len(neighbours) - PLANNED_NEIGHBOURS
    runs = [
        runner.run_impact(neighbour_name(k, sign), PLANNER, q, 1.0, 1.0, direction=k, sign=sign)
        for k, sign, q in neighbours
    ]
    penetration = np.asarray(answer.sweep_predicted_penetration)
    best = int(np.argmin(penetration))
    configurations = np.asarray(answer.sweep_configurations).reshape(-1, runner.arm.n)
    runs.append(
        runner.run_impact(
            SWEEP_BEST,
            PLANNER,
            configurations[best],
            1.0,
            1.0,
            link_angle=float(answer.sweep_link_angle[best]),
            branch=int(answer.sweep_branch[best]),
            predicted_by_planner=float(penetration[best]),
        )
    )
    return runs


@experiment(STABILITY, lambda c: 1)
def stability(runner: ExperimentRunner) -> list[ImpactRun]:
    """One impact beyond the h1 limit of the sampled loop at the baseline configuration:
    the loop is unstable there (the joint rates grow until the torque saturates)."""
    limit = runner.predict.stability_limit(runner.baseline(), runner.config.fig6_h2)
    if not math.isfinite(limit.h1_limit):
        runner.total -= 1
        return []
    h1 = round(runner.config.beyond_limit_fraction * limit.h1_limit, 2)
    model = runner.predict.linear_model(runner.baseline(), limit.h1_limit, runner.config.fig6_h2)
    radius = {  # the limit is where the held loop's spectral radius in contact crosses 1
        f"radius_{side}": model.with_gains(h1=factor * limit.h1_limit).spectral_radius()
        for side, factor in (("below", 0.999), ("above", 1.001))
    }
    return [
        runner.run_impact(
            f"stability_h1_{h1:g}",
            STABILITY,
            runner.baseline(),
            h1,
            runner.config.fig6_h2,
            unstable=True,
            h1_limit=limit.h1_limit,
            h1_limit_free=limit.h1_limit_free,
            limit_fraction=runner.config.beyond_limit_fraction,
            **radius,
        )
    ]


OTHER_GATE = "other_gate"


def other_activation(activation: str) -> str:
    """The gate the ``other_gate`` experiment runs beside the job's."""
    return "on_contact" if activation == "always" else "always"


@experiment(OTHER_GATE, lambda c: len(PLANNER_CRITERIA) + 1)
def other_gate(runner: ExperimentRunner) -> list[ImpactRun | None]:
    """The plans for the controller's other gate and the baseline, run with that gate."""
    gate = other_activation(runner.config.activation)
    runs = []
    for criterion in PLANNER_CRITERIA:
        answer = runner.client.plan(runner.plan_request(criterion, activation=gate))
        runs.append(
            runner.run_impact(
                f"{OTHER_GATE}_{gate}_{criterion}",
                OTHER_GATE,
                np.asarray(answer.configuration.position),
                1.0,
                1.0,
                activation=gate,
                planner_answer={
                    "criterion": criterion,
                    "activation": gate,
                    "a_x": answer.a_x,
                    "predicted_linear_peak_penetration": answer.predicted_linear_peak_penetration,
                },
            )
        )
    runs.append(
        runner.run_impact(
            f"{OTHER_GATE}_{gate}_baseline",
            OTHER_GATE,
            runner.baseline(),
            1.0,
            1.0,
            activation=gate,
        )
    )
    return runs


SAFE_SPEED = "safe_speed"


@experiment(SAFE_SPEED, lambda c: 4)
def safe_speed(runner: ExperimentRunner) -> list[ImpactRun | None]:
    """The fastest approach the job's force limit allows: at the planner's
    ``max_approach_speed`` posture and at the baseline, an impact at v_max and, where the force
    (not a joint's speed limit) bounds it, one 5 % faster; the effective-mass speed beside."""
    limit = runner.config.force_limit
    answer = runner.client.plan(runner.plan_request("max_approach_speed", force_limit=limit))
    nominal, mass_speed = runner.predict.safe_speed(runner.baseline(), 1.0, 1.0, limit)
    cases = (
        ("planned", np.asarray(answer.configuration.position), answer.max_approach_speed,
         answer.max_approach_speed_joint_limit, answer.max_approach_speed_effective_mass),
        ("nominal", runner.baseline(), nominal.speed, nominal.joint_speed_limit, mass_speed),
    )  # fmt: skip
    runs: list[ImpactRun | None] = []
    for label, q, speed, joint_limit, baseline in cases:
        for factor in (1.0, 1.05):
            if factor * speed > joint_limit:  # the joints cannot go faster: nothing to run
                runner.total -= 1
                continue
            runs.append(
                runner.run_impact(
                    f"{SAFE_SPEED}_{label}_x{factor:g}",
                    SAFE_SPEED,
                    q,
                    1.0,
                    1.0,
                    approach_speed=factor * speed,
                    force_limit=limit,
                    posture=label,
                    factor=factor,
                    safe_speed=speed,
                    joint_speed_limit=joint_limit,
                    effective_mass_speed=baseline,
                )
            )
    return runs


#: Every registered experiment's name, in the order the job runs them.
EXPERIMENTS: tuple[str, ...] = tuple(REGISTRY)


def run_experiments(
    runner: ExperimentRunner,
) -> tuple[dict[str, list[ImpactRun]], dict[str, float]]:
    """Run the configured experiments in order; return their runs and wall times [s] by name."""
    results: dict[str, list[ImpactRun]] = {}
    seconds: dict[str, float] = {}
    started = time.monotonic()
    runner.warm_up()
    seconds["warm_up"] = time.monotonic() - started
    for name in runner.config.experiments:
        started = time.monotonic()
        runs = REGISTRY[name].run(runner)
        results[name] = [run for run in runs if run is not None]
        seconds[name] = time.monotonic() - started
    runner.write_scenes()  # the last impacts' 3-D scenes: their counts complete the runs
    runner.figures.start(results)  # drawn in a worker while the report draws the others
    return results, seconds


__all__ = [
    "EXPERIMENTS",
    "REGISTRY",
    "Experiment",
    "ImpactRun",
    "JobConfig",
    "SkippedImpact",
    "experiment",
    "run_experiments",
]
