"""The paper's experiments (Section 5), each a registered :class:`Experiment`, and the job's
configuration.

- ``fig4``: tip position vs time for several h1 at θ = (60°, −60°, −60°) (Figure 4);
- ``fig5``: peak penetration vs h2 at small h1 (Figure 5);
- ``fig6``: peak penetration vs h1 (Figure 6);
- ``fig78``: peak penetration vs k_x/m_x and vs a_x over the self-motion of the contact point,
  both elbow branches (Figures 7 and 8), each beside the 1-D model's prediction;
- ``planner``: the planner's a_x-optimal configuration against the paper's test configuration,
  and its least-penetration configuration (the sampled linear model) checked by simulating it,
  its neighbours on the self-motion and the best sample of its sweep;
- ``stability``: one impact just beyond the stability limit of the sampled (1 kHz) loop.

An experiment is a function of the :class:`~impact_bringup.runner.ExperimentRunner` (which
runs, measures and predicts one impact at a time) registered with :func:`experiment` together
with how many impacts it plans for a :class:`JobConfig`. Adding one is that function alone; the
names of its runs that other modules read (:mod:`impact_bringup.claims`) are constants here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from impact_bringup.impact_run import ImpactRun, SkippedImpact
from impact_bringup.runner import ExperimentRunner
from impact_dynamics import paper, planar_3r_from_arm

#: The experiments' names: the keys of their runs in the results and in summary.json.
FIG4, FIG5, FIG6, FIG78, PLANNER, STABILITY = (
    "fig4",
    "fig5",
    "fig6",
    "fig78",
    "planner",
    "stability",
)
#: The planner experiment's criteria, and the names of its runs at the paper's configuration,
#: at the neighbours (φ − step, φ + step) of its least-penetration answer and at the best
#: sample of its sweep.
PLANNER_CRITERIA = ("a_x", "peak_penetration")
PAPER_CONFIGURATION = "planner_paper_configuration"
NEIGHBOURS = ("planner_neighbour_minus", "planner_neighbour_plus")
SWEEP_BEST = "planner_sweep_best"


def optimum_name(criterion: str) -> str:
    """The name of the planner experiment's run at the optimum of ``criterion``."""
    return f"planner_{criterion}_optimum"


@dataclass(frozen=True)
class Experiment:
    """One experiment of the job.

    Attributes:
        name: the key of its runs in the results and summary.json.
        impacts: how many impacts it plans for a configuration (for progress; a run that
            skips some lowers the runner's total).
        run: runs its impacts; returns them, None for each impact skipped.
    """

    name: str
    impacts: Callable[[JobConfig], int]
    run: Callable[[ExperimentRunner], list[ImpactRun | None]]


#: The registered experiments by name, in the order the job runs them.
REGISTRY: dict[str, Experiment] = {}

ExperimentFunction = Callable[[ExperimentRunner], list[ImpactRun | None]]


def experiment(
    name: str, impacts: Callable[[JobConfig], int]
) -> Callable[[ExperimentFunction], Experiment]:
    """Register the decorated function as the experiment ``name`` planning ``impacts``."""

    def register(run: ExperimentFunction) -> Experiment:
        if name in REGISTRY:
            raise ValueError(f"experiment {name!r} is registered twice")
        REGISTRY[name] = Experiment(name, impacts, run)
        return REGISTRY[name]

    return register


@dataclass
class JobConfig:
    """Parameters of one main-job run (SI units, radians unless the name says ``_deg``)."""

    #: names of registered experiments, run in this order (default: all, in registry order)
    experiments: tuple[str, ...] = field(default_factory=lambda: tuple(REGISTRY))
    wall_point: tuple[float, float] = paper.WALL_POINT
    wall_normal: tuple[float, float] = paper.WALL_NORMAL
    approach_speed: float = paper.APPROACH_SPEED
    paper_q_deg: tuple[float, float, float] = paper.TEST_Q_DEG  # Figs. 4-6, planner baseline
    fig4_h1: tuple[float, ...] = (0.0, 1.0, 5.0, 20.0)
    h1_values: tuple[float, ...] = (0.0, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
    h2_values: tuple[float, ...] = (0.01, 0.1, 1.0, 10.0)
    fig5_h1: float = 0.01
    fig6_h2: float = 1.0
    sweep_points: int = 20
    duration: float = 0.1
    kd: tuple[float, float, float] = paper.KD
    wall_stiffness: float = paper.WALL_STIFFNESS
    #: the simulator's publish period = the lockstep controller's period [s]
    control_period: float = 1e-3
    #: Fig. 6 is extended by these fractions of the stability limit on h1 (paper configuration)
    fig6_limit_fractions: tuple[float, ...] = (0.9, 0.97)
    #: the ``stability`` experiment's h1, as a fraction of the limit (> 1: unstable)
    beyond_limit_fraction: float = 1.03
    #: the planner's least-penetration answer is compared with its neighbours at ± this [rad]
    planner_neighbour_step: float = math.radians(0.5)
    #: the arm (impact_dynamics.robots): the paper's, or another arm's scenario
    robot: str = "paper_3r"

    def planned_impacts(self) -> int:
        """How many impacts the chosen experiments run (for progress)."""
        return sum(REGISTRY[name].impacts(self) for name in self.experiments)


@experiment(FIG4, lambda c: len(c.fig4_h1))
def fig4(runner: ExperimentRunner) -> list[ImpactRun]:
    """Tip motion vs time for several h1 (Figure 4)."""
    return [
        runner.run_impact(f"fig4_h1_{h1:g}", FIG4, runner.paper_q(), h1, 1.0)
        for h1 in runner.config.fig4_h1
    ]


@experiment(FIG5, lambda c: len(c.h2_values))
def fig5(runner: ExperimentRunner) -> list[ImpactRun]:
    """Peak penetration vs h2 at h1 = fig5_h1 (Figure 5)."""
    h1 = runner.config.fig5_h1
    return [
        runner.run_impact(f"fig5_h2_{h2:g}", FIG5, runner.paper_q(), h1, h2)
        for h2 in runner.config.h2_values
    ]


@experiment(FIG6, lambda c: len(c.h1_values) + len(c.fig6_limit_fractions))
def fig6(runner: ExperimentRunner) -> list[ImpactRun]:
    """Peak penetration vs h1 at h2 = fig6_h2 (Figure 6)."""
    h2 = runner.config.fig6_h2
    runs = [
        runner.run_impact(f"fig6_h1_{h1:g}", FIG6, runner.paper_q(), h1, h2)
        for h1 in runner.config.h1_values
    ]
    # extended up to the stability limit of the sampled loop (not beyond: see `stability`)
    limit = runner.stability_limit(h2=h2).h1_limit
    for fraction in runner.config.fig6_limit_fractions if math.isfinite(limit) else ():
        h1 = round(fraction * limit, 2)
        runs.append(
            runner.run_impact(
                f"fig6_h1_{h1:g}",
                FIG6,
                runner.paper_q(),
                h1,
                h2,
                h1_limit=limit,
                limit_fraction=fraction,
            )
        )
    return runs


@experiment(FIG78, lambda c: 2 * c.sweep_points)
def fig78(runner: ExperimentRunner) -> list[ImpactRun]:
    """Impacts along the self-motion of the contact point, both branches (Figures 7, 8)."""
    answer = runner.client.plan(runner.plan_request(sweep=True))
    link = np.asarray(answer.sweep_link_angle)
    branch = np.asarray(answer.sweep_branch)
    runs = []
    planar = planar_3r_from_arm(runner.arm)
    point = np.asarray(runner.config.wall_point, dtype=float)
    for b in (1, -1):
        angles = np.sort(link[branch == b])
        if angles.size == 0:
            continue
        picks = np.linspace(0, angles.size - 1, runner.config.sweep_points).round().astype(int)
        for i, phi in enumerate(angles[np.unique(picks)]):
            q = planar.inverse(point, float(phi), b)
            runs.append(
                runner.run_impact(
                    f"fig78_b{'+' if b > 0 else '-'}{i:02d}",
                    FIG78,
                    q,
                    1.0,
                    1.0,
                    branch=b,
                    link_angle=float(phi),
                )
            )
    # Count what was skipped (fewer samples than asked) so progress totals stay right.
    runner.total -= 2 * runner.config.sweep_points - len(runs)
    return runs


@experiment(PLANNER, lambda c: len(PLANNER_CRITERIA) + 1 + len(NEIGHBOURS) + 1)
def planner(runner: ExperimentRunner) -> list[ImpactRun]:
    """The planner's a_x-optimal configuration (the paper's criterion) and its
    peak-penetration-optimal one (eq. 35 with both a_x and c_x) against the paper's
    test configuration."""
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
                    "predicted_linear_peak_penetration": (
                        answer.predicted_linear_peak_penetration
                    ),
                    "h1_stable_limit": answer.h1_stable_limit,
                    "stability_margin": answer.stability_margin,
                },
            )
        )
    runs.append(
        runner.run_impact(PAPER_CONFIGURATION, PLANNER, runner.paper_q(), 1.0, 1.0)
    )
    if runner.planner_check_applies:
        runs.extend(_planner_check(runner))
    else:
        runner.total -= len(NEIGHBOURS) + 1
    return runs


def _planner_check(runner: ExperimentRunner) -> list[ImpactRun]:
    """The least-penetration answer's neighbours on the self-motion (φ ± a step) and the
    best sample of the planner's own sweep, simulated: the answer should penetrate least."""
    answer = runner.client.plan(runner.plan_request("peak_penetration", sweep=True))
    planar = planar_3r_from_arm(runner.arm)
    point = np.asarray(runner.config.wall_point, dtype=float)
    step = runner.config.planner_neighbour_step
    runs = []
    for sign, name in zip((-1, 1), NEIGHBOURS, strict=True):
        phi = answer.link_angle + sign * step
        runs.append(
            runner.run_impact(
                name,
                PLANNER,
                planar.inverse(point, phi, int(answer.branch)),
                1.0,
                1.0,
                link_angle=phi,
                branch=int(answer.branch),
            )
        )
    penetration = np.asarray(answer.sweep_predicted_penetration)
    best = int(np.argmin(penetration))
    phi, branch = float(answer.sweep_link_angle[best]), int(answer.sweep_branch[best])
    runs.append(
        runner.run_impact(
            SWEEP_BEST,
            PLANNER,
            planar.inverse(point, phi, branch),
            1.0,
            1.0,
            link_angle=phi,
            branch=branch,
            predicted_by_planner=float(penetration[best]),
        )
    )
    return runs


@experiment(STABILITY, lambda c: 1)
def stability(runner: ExperimentRunner) -> list[ImpactRun]:
    """One impact beyond the h1 limit of the sampled loop at the paper's configuration:
    the loop is unstable there (the joint rates grow until the torque saturates)."""
    limit = runner.stability_limit(h2=runner.config.fig6_h2)
    if not math.isfinite(limit.h1_limit):
        runner.total -= 1
        return []
    h1 = round(runner.config.beyond_limit_fraction * limit.h1_limit, 2)
    return [
        runner.run_impact(
            f"stability_h1_{h1:g}",
            STABILITY,
            runner.paper_q(),
            h1,
            runner.config.fig6_h2,
            h1_limit=limit.h1_limit,
            h1_limit_free=limit.h1_limit_free,
            limit_fraction=runner.config.beyond_limit_fraction,
        )
    ]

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
        own = runner.own_experiment(name)
        runs = own() if own is not None else REGISTRY[name].run(runner)
        results[name] = [run for run in runs if run is not None]
        seconds[name] = time.monotonic() - started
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
