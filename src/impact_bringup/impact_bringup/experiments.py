"""The paper's experiments (Section 5), run through the ROS graph, one recorded impact at a time.

- ``fig4``: tip position vs time for several h1 at θ = (60°, −60°, −60°) (Figure 4);
- ``fig5``: peak penetration vs h2 at small h1 (Figure 5);
- ``fig6``: peak penetration vs h1 (Figure 6);
- ``fig78``: peak penetration vs k_x/m_x and vs a_x over the self-motion of the contact point,
  both elbow branches (Figures 7 and 8), each beside the 1-D model's prediction;
- ``planner``: the planner's a_x-optimal configuration against the paper's test configuration,
  and its least-penetration configuration (the sampled linear model) checked by simulating it,
  its neighbours on the self-motion and the best sample of its sweep;
- ``stability``: one impact just beyond the stability limit of the sampled (1 kHz) loop.

Every impact is measured on the simulator's exact within-step peaks and predicted twice: by
the paper's 1-D model (eq. 35) and by the sampled linear model of
:mod:`impact_dynamics.sampled_impact`, whose effects switched off one by one split the 1-D
model's error into its causes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from sensor_msgs.msg import JointState

from impact_bringup.client import RECORDED_TOPICS, ImpactWindow, SuiteClient, SuiteError
from impact_bringup.metrics import ImpactMetrics, impact_metrics
from impact_bringup.recording import McapRecorder, write_csv
from impact_bringup.scene_recording import record_window_markers
from impact_dynamics import ArmModel, paper, planar_3r_from_arm, predict_impact, unit_direction
from impact_dynamics.sampled_impact import (
    SampledImpactModel,
    StabilityLimit,
    error_budget,
    stable_h1_limit,
)
from impact_dynamics.self_motion import indices_batch
from impact_interfaces.srv import PlanImpact, ResetSimulation
from impact_sim.contact import Wall
from impact_sim.stepper import validate_reset

EXPERIMENTS = ("fig4", "fig5", "fig6", "fig78", "planner", "stability")
JOINT_NAMES = ("joint1", "joint2", "joint3")

#: An impact configuration must bring the tip to the wall within this fraction of the recorded
#: window at the approach speed (the gap ≤ fraction × v₀ × duration), so that the impact itself
#: is recorded; the paper's tests start with the tip on the wall (gap 0).
MAX_APPROACH_FRACTION = 0.25


@dataclass
class JobConfig:
    """Parameters of one main-job run (SI units, radians unless the name says ``_deg``)."""

    experiments: tuple[str, ...] = EXPERIMENTS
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
    robot: str = "paper_3r"

    def planned_impacts(self) -> int:
        """How many impacts the chosen experiments run (for progress)."""
        count = {
            "fig4": len(self.fig4_h1),
            "fig5": len(self.h2_values),
            "fig6": len(self.h1_values) + len(self.fig6_limit_fractions),
            "fig78": 2 * self.sweep_points,
            "planner": 6,
            "stability": 1,
        }
        return sum(count[name] for name in self.experiments)


@dataclass(frozen=True)
class SkippedImpact:
    """An impact that was not run because its configuration cannot give one, and why."""

    name: str
    experiment: str
    q: list[float]
    reason: str

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        return {
            "name": self.name,
            "experiment": self.experiment,
            "q_deg": [math.degrees(v) for v in self.q],
            "reason": self.reason,
        }


@dataclass
class ImpactRun:
    """One recorded impact: what was asked, what the simulator measured, what eq. 35 predicts."""

    name: str
    experiment: str
    q: list[float]
    h1: float
    h2: float
    start_time: float
    metrics: ImpactMetrics
    predicted: dict[str, float]
    indices: dict[str, float]
    extra: dict[str, Any] = field(default_factory=dict)
    csv: str = ""
    counts: dict[str, int] = field(default_factory=dict)
    trace_t: list[float] = field(default_factory=list)
    trace_penetration: list[float] = field(default_factory=list)
    predicted_linear: dict[str, Any] = field(default_factory=dict)
    error_budget: dict[str, float] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary (no traces)."""
        return {
            "name": self.name,
            "experiment": self.experiment,
            "q_deg": [math.degrees(v) for v in self.q],
            "h1": self.h1,
            "h2": self.h2,
            "sim_start_time": self.start_time,
            "measured": self.metrics.as_dict(),
            "predicted_1d": self.predicted,
            "predicted_linear": self.predicted_linear,
            "error_budget_1d": self.error_budget,
            "indices": self.indices,
            "csv": self.csv,
            "messages": self.counts,
            **self.extra,
        }


CSV_HEADER = (
    "t",
    "q1",
    "q2",
    "q3",
    "dq1",
    "dq2",
    "dq3",
    "tau1",
    "tau2",
    "tau3",
    "penetration",
    "normal_velocity",
    "normal_force",
    "tip_x",
    "tip_y",
    "in_contact",
    "cmd1",
    "cmd2",
    "cmd3",
    "ctrl_active",
    "ctrl_saturated",
    "ctrl_a_x",
    "peak_penetration",
    "peak_penetration_t",
)


def window_rows(window: ImpactWindow) -> list[list[Any]]:
    """One CSV row per joint state of the window, joined by stamp with contact and command."""
    by_stamp: dict[str, dict[int, Any]] = {
        topic: {m.stamp_ns: m.msg for m in window.messages[topic]}
        for topic in ("/impact_sim/contact", "/joint_commands", "/impact_controller/state")
    }
    rows = []
    for rec in window.messages["/joint_states"]:
        js, stamp = rec.msg, rec.stamp_ns
        contact = by_stamp["/impact_sim/contact"].get(stamp)
        command = by_stamp["/joint_commands"].get(stamp)
        state = by_stamp["/impact_controller/state"].get(stamp)
        nan3 = [math.nan] * 3
        rows.append(
            [
                (stamp - window.start_ns) / 1e9,
                *js.position,
                *js.velocity,
                *(js.effort if len(js.effort) == 3 else nan3),
                *(
                    [
                        contact.penetration,
                        contact.normal_velocity,
                        contact.normal_force,
                        contact.tip.x,
                        contact.tip.y,
                        int(contact.in_contact),
                    ]
                    if contact
                    else [math.nan] * 6
                ),
                *(command.effort if command and len(command.effort) == 3 else nan3),
                *(
                    [int(state.active), int(state.saturated), state.a_x]
                    if state
                    else [math.nan] * 3
                ),
                # the largest penetration within the step that ended here, and when
                *(
                    [
                        contact.peak_penetration,
                        contact.peak_penetration_time - window.start_ns / 1e9,
                    ]
                    if contact
                    else [math.nan] * 2
                ),
            ]
        )
    return rows


class ExperimentRunner:
    """Runs impacts through the suite and writes the recording, CSVs and per-impact results.

    Args:
        client: the connected :class:`SuiteClient`.
        recorder: the run's MCAP file.
        csv_dir: where each impact's CSV goes.
        config: the job's parameters.
        progress: called after each impact with (done, total).
    """

    def __init__(
        self,
        client: SuiteClient,
        recorder: McapRecorder,
        csv_dir: Path,
        config: JobConfig,
        progress: Callable[[int, int, str], None] | None = None,
    ) -> None:
        self.client = client
        self.recorder = recorder
        self.csv_dir = csv_dir
        self.config = config
        self.progress = progress or (lambda done, total, name: None)
        self.arm = ArmModel()
        self.total = config.planned_impacts()
        self.done = 0
        self.runs: list[ImpactRun] = []
        self.skipped: list[SkippedImpact] = []
        self.normal = unit_direction(np.asarray(config.wall_normal, dtype=float), 2)
        self.wall = Wall(
            point=config.wall_point, normal=tuple(self.normal), stiffness=config.wall_stiffness
        )

    # --- feasibility --------------------------------------------------------------------
    def why_not(self, q: np.ndarray) -> str | None:
        """Why an impact from q cannot happen in this window, or None when it can.

        Checks what the simulator's reset checks (joint limits, tip not inside the wall, an
        approach velocity exists) and that the tip reaches the wall early in the window: its
        gap to the wall must be at most MAX_APPROACH_FRACTION × v₀ × duration.
        """
        cfg = self.config
        try:
            validate_reset(self.arm, self.wall, q, None, cfg.approach_speed)
        except ValueError as exc:
            return str(exc)
        gap = -self.wall.penetration(self.arm.tip_position(q))
        reach = MAX_APPROACH_FRACTION * cfg.approach_speed * cfg.duration
        if gap > reach:
            return (
                f"the tip starts {gap:.4g} m from the wall; at {cfg.approach_speed:g} m/s it "
                f"covers only {reach:.4g} m in the first {MAX_APPROACH_FRACTION:.0%} of the "
                f"{cfg.duration:g} s window"
            )
        return None

    def skip(self, name: str, experiment: str, q: np.ndarray, reason: str) -> None:
        """Record an impact that is not run (counted as done for progress)."""
        self.skipped.append(SkippedImpact(name, experiment, [float(v) for v in q], reason))
        self.done += 1
        self.progress(self.done, self.total, f"{name} (skipped)")

    # --- prediction ---------------------------------------------------------------------
    def indices(self, q: np.ndarray, h1: float) -> tuple[dict[str, float], dict[str, float]]:
        """Indices at q along u = −n and eq. 35's prediction (Pinocchio H and J)."""
        k = self.arm.kinematics(q)
        ind = indices_batch(
            k.H[None],
            k.J[None],
            -self.normal,
            np.asarray(self.config.kd),
            h1=h1,
            wall_stiffness=self.config.wall_stiffness,
            approach_speed=self.config.approach_speed,
        )
        indices = {
            "a_x": float(ind.a_x[0]),
            "c_x": float(ind.c_x[0]),
            "effective_mass": float(ind.effective_mass[0]),
            "effective_mass_locked": float(ind.effective_mass_locked[0]),
            "k_x_over_m_x": float(ind.k_x_over_m_x[0]),
        }
        try:
            pred = predict_impact(indices["a_x"], indices["c_x"], self.config.approach_speed)
            predicted = {
                "peak_penetration": pred.peak_penetration,
                "time_to_peak": pred.time_to_peak,
                "separation_time": pred.separation_time
                if math.isfinite(pred.separation_time)
                else None,
                "peak_force": pred.peak_force(self.config.wall_stiffness),
                "regime": pred.regime,
            }
        except ValueError as exc:
            predicted = {"error": str(exc)}
        return indices, predicted

    def linear_model(self, q: np.ndarray, h1: float, h2: float) -> SampledImpactModel:
        """The sampled linear impact model at q for the job's wall, K_D and control period."""
        cfg = self.config
        return SampledImpactModel.from_arm(
            self.arm,
            q,
            -self.normal,
            cfg.kd,
            h1=h1,
            h2=h2,
            wall_stiffness=cfg.wall_stiffness,
            period=cfg.control_period,
        )

    def linear_prediction(
        self, q: np.ndarray, h1: float, h2: float, simulated_peak: float
    ) -> tuple[dict[str, Any], dict[str, float]]:
        """The linear model's prediction at q and the 1-D model's error split into causes
        (each relative to ``simulated_peak``; see :class:`~impact_dynamics.sampled_impact.
        ErrorBudget`)."""
        try:
            model = self.linear_model(q, h1, h2)
            impact = model.simulate(approach_speed=self.config.approach_speed)
            budget = error_budget(model, self.config.approach_speed)
        except ValueError as exc:
            return {"error": str(exc)}, {}
        predicted = {
            k: impact.as_dict()[k]
            for k in (
                "peak_penetration",
                "time_of_peak",
                "peak_force",
                "contact_duration",
                "separation_velocity",
                "restitution",
            )
        }
        causes = budget.causes(simulated_peak)
        causes["total"] = budget.one_d / simulated_peak - 1.0
        return predicted, causes

    def stability_limit(self, q: np.ndarray | None = None, h2: float = 1.0) -> StabilityLimit:
        """The h1 limit of the sampled loop at q (the paper's configuration by default)."""
        return stable_h1_limit(self.linear_model(self.paper_q() if q is None else q, 1.0, h2))

    # --- one impact ---------------------------------------------------------------------
    def reset_request(self, q: np.ndarray) -> ResetSimulation.Request:
        """Reset at q with the net-only approach of the configured speed, wall moved there."""
        cfg = self.config
        request = ResetSimulation.Request()
        request.state = JointState(name=list(JOINT_NAMES), position=[float(v) for v in q])
        request.approach_speed = float(cfg.approach_speed)
        request.move_wall = True
        request.wall_point.x, request.wall_point.y = map(float, cfg.wall_point)
        request.wall_normal.x, request.wall_normal.y = map(float, self.normal)
        return request

    def warm_up(self, attempts: int = 10) -> int:
        """Run unrecorded impacts until the whole loop answers: every step commanded, and the
        controller's contact gate switched on by the wall force (so DDS discovery between the
        simulator and the controller is complete on every topic). Returns the attempts used.

        Raises:
            SuiteError: the loop never closed.
        """
        self.client.set_controller(h1=1.0, h2=1.0)
        q = self.paper_q()
        if self.why_not(q) is not None:  # another wall: warm up where an impact happens
            q = np.asarray(self.client.plan(self.plan_request()).configuration.position)
        for attempt in range(1, attempts + 1):
            window = self.client.record_impact(self.reset_request(q), 0.02, resend_reset=True)
            states = window.messages["/impact_controller/state"]
            contact = window.messages["/impact_sim/contact"]
            timeouts = (
                contact[-1].msg.timeout_steps - contact[0].msg.timeout_steps if contact else 1
            )
            if states and any(m.msg.active for m in states) and timeouts == 0:
                return attempt
            time.sleep(0.5)
        raise SuiteError(
            f"the simulator-controller loop did not close in {attempts} warm-up impacts"
        )

    def run_impact(
        self, name: str, experiment: str, q: np.ndarray, h1: float, h2: float, **extra: Any
    ) -> ImpactRun | None:
        """Set h1/h2, reset at q with the net-only approach, record, measure, predict.

        Returns None, with the impact recorded in :attr:`skipped`, when q cannot give an
        impact on this wall (:meth:`why_not`); nothing is sent to the suite then.
        """
        cfg = self.config
        reason = self.why_not(np.asarray(q, dtype=float))
        if reason is not None:
            self.skip(name, experiment, q, reason)
            return None
        taken = {run.name for run in self.runs}
        if name in taken:  # repeated settings: keep every impact's CSV and metadata apart
            name = next(
                f"{name}_{i}" for i in range(2, len(taken) + 2) if f"{name}_{i}" not in taken
            )
        self.client.set_controller(h1=float(h1), h2=float(h2))
        window = self.client.record_impact(self.reset_request(q), cfg.duration)
        contact = window.messages["/impact_sim/contact"]
        if contact and contact[-1].msg.timeout_steps != contact[0].msg.timeout_steps:
            missed = contact[-1].msg.timeout_steps - contact[0].msg.timeout_steps
            raise SuiteError(f"{name}: the controller missed {missed} lockstep steps (timeouts)")
        for topic, messages in window.messages.items():
            for m in messages:
                self.recorder.write(topic, m.data, m.stamp_ns, m.stamp_ns)
        # the 3-D scene is drawn for planar arms (impact_sim.scene); a spatial arm's recording
        # has its states, wrenches and /robot_description
        markers = record_window_markers(self.recorder, window, self.arm) if self.arm.m == 2 else 0
        self.recorder.add_metadata(
            f"impact/{name}",
            {
                "experiment": experiment,
                "start_ns": window.start_ns,
                "end_ns": window.end_ns,
                "h1": h1,
                "h2": h2,
                "q": list(map(float, q)),
            },
        )
        t = np.array([(m.stamp_ns - window.start_ns) / 1e9 for m in contact])
        pen = np.array([m.msg.penetration for m in contact])
        force = np.array([m.msg.normal_force for m in contact])
        start = window.start_ns / 1e9
        metrics = impact_metrics(
            t,
            pen,
            force,
            rate=np.array([m.msg.normal_velocity for m in contact]),
            step_peaks=(
                np.array([m.msg.peak_penetration for m in contact]),
                np.array([m.msg.peak_penetration_time - start for m in contact]),
                np.array([m.msg.peak_force for m in contact]),
            ),
            step_crossings=(
                np.array([_step_time(m.msg.contact_onset_time, start) for m in contact]),
                np.array([_step_time(m.msg.separation_time, start) for m in contact]),
            ),
        )
        try:  # what the 1 ms samples alone would have measured, for comparison
            sampled = impact_metrics(t, pen, force).peak_penetration
        except ValueError:  # the whole contact fell between two samples
            sampled = math.nan
        extra = {
            **extra,
            "peak_penetration_sampled": sampled if math.isfinite(sampled) else None,
            "joint_speed_growth": joint_speed_growth(window),
            "saturated_steps": sum(
                bool(m.msg.saturated) for m in window.messages["/impact_controller/state"]
            ),
        }
        rows = self.window_rows(window)
        csv_path = self.csv_dir / f"{name}.csv"
        write_csv(csv_path, self.csv_header, rows)
        indices, predicted = self.indices(np.asarray(q, dtype=float), h1)
        linear, budget = self.linear_prediction(
            np.asarray(q, dtype=float), h1, h2, metrics.peak_penetration
        )
        run = ImpactRun(
            name=name,
            experiment=experiment,
            q=[float(v) for v in q],
            h1=float(h1),
            h2=float(h2),
            start_time=window.start_ns / 1e9,
            metrics=metrics,
            predicted=predicted,
            indices=indices,
            extra=extra,
            csv=str(csv_path),
            counts={
                **{topic: len(msgs) for topic, msgs in window.messages.items()},
                "/impact_sim/markers": markers,
            },
            trace_t=t.tolist(),
            trace_penetration=pen.tolist(),
            predicted_linear=linear,
            error_budget=budget,
        )
        self.runs.append(run)
        self.done += 1
        self.progress(self.done, self.total, name)
        return run

    #: Columns of each impact's CSV (another arm's runner has its own).
    csv_header: tuple[str, ...] = CSV_HEADER

    def window_rows(self, window: ImpactWindow) -> list[list[Any]]:
        """The CSV rows of one impact (:func:`window_rows`)."""
        return window_rows(window)

    # --- experiments --------------------------------------------------------------------
    def paper_q(self) -> np.ndarray:
        """The paper's test configuration [rad]."""
        return np.radians(self.config.paper_q_deg)

    def fig4(self) -> list[ImpactRun]:
        """Tip motion vs time for several h1 (Figure 4)."""
        return [
            self.run_impact(f"fig4_h1_{h1:g}", "fig4", self.paper_q(), h1, 1.0)
            for h1 in self.config.fig4_h1
        ]

    def fig5(self) -> list[ImpactRun]:
        """Peak penetration vs h2 at h1 = fig5_h1 (Figure 5)."""
        h1 = self.config.fig5_h1
        return [
            self.run_impact(f"fig5_h2_{h2:g}", "fig5", self.paper_q(), h1, h2)
            for h2 in self.config.h2_values
        ]

    def fig6(self) -> list[ImpactRun]:
        """Peak penetration vs h1 at h2 = fig6_h2 (Figure 6)."""
        h2 = self.config.fig6_h2
        runs = [
            self.run_impact(f"fig6_h1_{h1:g}", "fig6", self.paper_q(), h1, h2)
            for h1 in self.config.h1_values
        ]
        # extended up to the stability limit of the sampled loop (not beyond: see `stability`)
        limit = self.stability_limit(h2=h2).h1_limit
        for fraction in self.config.fig6_limit_fractions if math.isfinite(limit) else ():
            h1 = round(fraction * limit, 2)
            runs.append(
                self.run_impact(
                    f"fig6_h1_{h1:g}",
                    "fig6",
                    self.paper_q(),
                    h1,
                    h2,
                    h1_limit=limit,
                    limit_fraction=fraction,
                )
            )
        return runs

    def stability(self) -> list[ImpactRun]:
        """One impact beyond the h1 limit of the sampled loop at the paper's configuration:
        the loop is unstable there (the joint rates grow until the torque saturates)."""
        limit = self.stability_limit(h2=self.config.fig6_h2)
        if not math.isfinite(limit.h1_limit):
            self.total -= 1
            return []
        h1 = round(self.config.beyond_limit_fraction * limit.h1_limit, 2)
        return [
            self.run_impact(
                f"stability_h1_{h1:g}",
                "stability",
                self.paper_q(),
                h1,
                self.config.fig6_h2,
                h1_limit=limit.h1_limit,
                h1_limit_free=limit.h1_limit_free,
                limit_fraction=self.config.beyond_limit_fraction,
            )
        ]

    def plan_request(self, criterion: str = "a_x", sweep: bool = False) -> PlanImpact.Request:
        """A /plan_impact request for the configured wall (h1 = h2 = 1, the job's period)."""
        cfg = self.config
        request = PlanImpact.Request()
        request.h2 = 1.0
        request.control_period = float(cfg.control_period)
        request.wall_normal.x, request.wall_normal.y = map(float, self.normal)
        request.contact_point.x, request.contact_point.y = map(float, cfg.wall_point)
        request.criterion = criterion
        request.approach_speed = float(cfg.approach_speed)
        request.h1 = 1.0
        request.wall_stiffness = float(cfg.wall_stiffness)
        request.return_sweep = sweep
        return request

    def fig78(self) -> list[ImpactRun]:
        """Impacts along the self-motion of the contact point, both branches (Figures 7, 8)."""
        answer = self.client.plan(self.plan_request(sweep=True))
        link = np.asarray(answer.sweep_link_angle)
        branch = np.asarray(answer.sweep_branch)
        runs = []
        planar = planar_3r_from_arm(self.arm)
        point = np.asarray(self.config.wall_point, dtype=float)
        for b in (1, -1):
            angles = np.sort(link[branch == b])
            if angles.size == 0:
                continue
            picks = np.linspace(0, angles.size - 1, self.config.sweep_points).round().astype(int)
            for i, phi in enumerate(angles[np.unique(picks)]):
                q = planar.inverse(point, float(phi), b)
                runs.append(
                    self.run_impact(
                        f"fig78_b{'+' if b > 0 else '-'}{i:02d}",
                        "fig78",
                        q,
                        1.0,
                        1.0,
                        branch=b,
                        link_angle=float(phi),
                    )
                )
        # Count what was skipped (fewer samples than asked) so progress totals stay right.
        self.total -= 2 * self.config.sweep_points - len(runs)
        return runs

    def planner(self) -> list[ImpactRun]:
        """The planner's a_x-optimal configuration (the paper's criterion) and its
        peak-penetration-optimal one (eq. 35 with both a_x and c_x) against the paper's
        test configuration."""
        runs = []
        for criterion in ("a_x", "peak_penetration"):
            answer = self.client.plan(self.plan_request(criterion))
            runs.append(
                self.run_impact(
                    f"planner_{criterion}_optimum",
                    "planner",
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
            self.run_impact("planner_paper_configuration", "planner", self.paper_q(), 1.0, 1.0)
        )
        runs.extend(self.planner_check())
        return runs

    def planner_check(self) -> list[ImpactRun]:
        """The least-penetration answer's neighbours on the self-motion (φ ± a step) and the
        best sample of the planner's own sweep, simulated: the answer should penetrate least."""
        answer = self.client.plan(self.plan_request("peak_penetration", sweep=True))
        planar = planar_3r_from_arm(self.arm)
        point = np.asarray(self.config.wall_point, dtype=float)
        step = self.config.planner_neighbour_step
        runs = []
        for sign, label in ((-1, "minus"), (1, "plus")):
            phi = answer.link_angle + sign * step
            runs.append(
                self.run_impact(
                    f"planner_neighbour_{label}",
                    "planner",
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
            self.run_impact(
                "planner_sweep_best",
                "planner",
                planar.inverse(point, phi, branch),
                1.0,
                1.0,
                link_angle=phi,
                branch=branch,
                predicted_by_planner=float(penetration[best]),
            )
        )
        return runs


def _step_time(value: float, start: float) -> float:
    """A ContactState time [s] on the window's clock; NaN for the message's "none" (-1)."""
    return value - start if value >= 0.0 else math.nan


def joint_speed_growth(window: ImpactWindow, samples: int = 10) -> float:
    """max |θ̇| over the window's last ``samples`` joint states / over its first ones: < 1 when
    the motion dies out, ≫ 1 when the loop is unstable."""
    speeds = [max(map(abs, m.msg.velocity), default=0.0) for m in window.messages["/joint_states"]]
    if len(speeds) < 2 * samples or max(speeds[:samples]) == 0.0:
        return math.nan
    return max(speeds[-samples:]) / max(speeds[:samples])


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
        results[name] = [run for run in getattr(runner, name)() if run is not None]
        seconds[name] = time.monotonic() - started
    return results, seconds


__all__ = [
    "EXPERIMENTS",
    "RECORDED_TOPICS",
    "ExperimentRunner",
    "ImpactRun",
    "JobConfig",
    "SkippedImpact",
    "run_experiments",
]
