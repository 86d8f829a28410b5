"""Runs one impact at a time through the ROS graph: feasibility, reset, record, measure, predict.

:class:`ExperimentRunner` is what every experiment of :mod:`impact_bringup.job.experiments` uses:
it checks that a configuration can give an impact on the job's wall, resets the simulator there
with the net-only approach, records the window (MCAP + CSV), measures it on the simulator's
exact within-step peaks and predicts it twice: by the paper's 1-D model (eq. 35) and by the
sampled linear model of :mod:`impact_dynamics.linear.sampled_impact`, whose effects switched off one
by one split the 1-D model's error into its causes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from sensor_msgs.msg import JointState

from impact_bringup.graph.client import ImpactWindow, SuiteClient, SuiteError
from impact_bringup.job.config import JobConfig, job_arm
from impact_bringup.job.impact_run import ImpactRun, SkippedImpact, csv_header, window_rows
from impact_bringup.job.recording import McapRecorder, write_csv
from impact_bringup.job.rendering import FigureRenders
from impact_bringup.job.scene_recording import raw_window, write_window_scene
from impact_bringup.job.worker import JobWorker
from impact_bringup.metrics import impact_metrics
from impact_bringup.prediction import with_causes
from impact_dynamics import ArmModel, unit_direction
from impact_dynamics.planning.contact_configuration import onto_contact_point
from impact_interfaces.srv import PlanImpact, ResetSimulation
from impact_sim.contact import Wall
from impact_sim.reset import validate_reset

#: An impact configuration must bring the tip to the wall within this fraction of the recorded
#: window at the approach speed (the gap ≤ fraction × v₀ × duration), so that the impact itself
#: is recorded; the paper's tests start with the tip on the wall (gap 0).
MAX_APPROACH_FRACTION = 0.25
#: No value yet (a parameter this runner has not set).
_UNSET = object()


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
        *,
        beside: bool = True,
    ) -> None:
        self.client = client
        self.recorder = recorder
        self.csv_dir = csv_dir
        self.config = config
        self.progress = progress or (lambda done, total, name: None)
        self.arm: ArmModel = job_arm(config.robot)
        self.total = config.planned_impacts()
        self.done = 0
        self.runs: list[ImpactRun] = []
        self.skipped: list[SkippedImpact] = []
        self.normal = unit_direction(np.asarray(config.wall_normal, dtype=float), self.arm.m)
        self.wall = Wall(
            point=tuple(config.wall_point),
            normal=tuple(self.normal),
            stiffness=config.wall_stiffness,
        )
        #: the impact's predictions (indices, 1-D and linear models, the stability limit)
        self.predict = config.predictor(self.arm, self.normal)
        #: the linear predictions and the recording's 3-D scenes, computed in a process of
        #: their own while the impacts run (``beside=False``: in this one, after each impact)
        self.worker = JobWorker(self.predict, in_process=not beside)
        #: Fig. 4's figures, drawn in the worker while the report draws the others
        #: (:mod:`impact_bringup.job.rendering`; it closes the worker then)
        self.figures = FigureRenders(
            self.worker,
            config.wall_point,
            config.wall_normal,
            csv_dir.parent / "figures",
            config.experiments,
        )
        #: the controller's parameters as last set by this runner (only changes are sent)
        self._controller: dict[str, Any] = {}
        #: impacts whose scene is still being made: (run, its future), in order
        self._scenes: list[tuple[ImpactRun, Any]] = []
        self.baseline_posture = np.asarray(config.test_q, dtype=float)
        try:  # the posture's inverse kinematics onto the contact point (itself when on it)
            self._baseline = onto_contact_point(
                self.arm, self.baseline_posture, np.asarray(config.wall_point, dtype=float)
            )
        except ValueError:  # no solution: the impacts there are skipped with the reason
            self._baseline = self.baseline_posture.copy()
        #: The columns of each impact's CSV (joints by index, the tip in the task axes).
        self.csv_header = csv_header(
            [str(i + 1) for i in range(self.arm.n)], axes=self.arm.task_axes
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

    # --- one impact ---------------------------------------------------------------------
    def reset_request(
        self, q: np.ndarray, approach_speed: float | None = None
    ) -> ResetSimulation.Request:
        """Reset at q with the net-only approach of the configured speed (or
        ``approach_speed`` [m/s]), wall moved there."""
        cfg = self.config
        request = ResetSimulation.Request()
        request.state = JointState(name=list(self.arm.joint_names), position=[float(v) for v in q])
        speed = cfg.approach_speed if approach_speed is None else approach_speed
        request.approach_speed = float(speed)
        request.move_wall = True
        set_xyz(request.wall_point, cfg.wall_point)
        set_xyz(request.wall_normal, self.normal)
        return request

    def warm_up(self, attempts: int = 10) -> int:
        """Run unrecorded impacts until the whole loop answers: every step commanded, and the
        controller's contact gate switched on by the wall force (so DDS discovery between the
        simulator and the controller is complete on every topic). Returns the attempts used.

        Raises:
            SuiteError: the loop never closed.
        """
        self.set_controller(h1=1.0, h2=1.0)
        q = self.baseline()
        if self.why_not(q) is not None:  # another wall: warm up where an impact happens
            q = np.asarray(self.client.plan(self.plan_request()).configuration.position)
        for attempt in range(1, attempts + 1):
            window = self.client.record_impact(
                self.reset_request(q), 0.02, 2.0, resend_reset=True, complete=False
            )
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
        self,
        name: str,
        experiment: str,
        q: np.ndarray,
        h1: float,
        h2: float,
        *,
        unstable: bool = False,
        activation: str | None = None,
        approach_speed: float | None = None,
        **extra: Any,
    ) -> ImpactRun | None:
        """Set h1/h2, reset at q with the net-only approach, record, measure, predict.

        ``activation``: the controller's gate for this impact, when not the job's (the
        controller is set to it for the impact and back after it; the prediction is for it);
        ``approach_speed``: another speed than the job's [m/s] (the prediction is for it).

        Returns None, with the impact recorded in :attr:`skipped`, when q cannot give an
        impact on this wall (:meth:`why_not`) or, unless ``unstable``, when h1 is beyond the
        stability limit of the sampled loop at q (:meth:`beyond_limit`); nothing is sent to
        the suite then.
        """
        cfg = self.config
        reason = self.why_not(np.asarray(q, dtype=float))
        if reason is None and not unstable:
            reason = self.predict.beyond_limit(np.asarray(q, dtype=float), h1, h2)
        if reason is not None:
            self.skip(name, experiment, q, reason)
            return None
        taken = {run.name for run in self.runs}
        if name in taken:  # repeated settings: keep every impact's CSV and metadata apart
            name = next(
                f"{name}_{i}" for i in range(2, len(taken) + 2) if f"{name}_{i}" not in taken
            )
        prediction = self.worker.submit(
            "prediction", np.asarray(q, dtype=float), h1, h2, activation, approach_speed
        )
        gate = activation or cfg.activation
        if gate != cfg.activation:
            self.set_controller(h1=float(h1), h2=float(h2), activation=gate)
        else:
            self.set_controller(h1=float(h1), h2=float(h2))
        try:
            window = self.client.record_impact(self.reset_request(q, approach_speed), cfg.duration)
        finally:
            if gate != cfg.activation:
                self.set_controller(activation=cfg.activation)
        contact = window.messages["/impact_sim/contact"]
        if contact and contact[-1].msg.timeout_steps != contact[0].msg.timeout_steps:
            missed = contact[-1].msg.timeout_steps - contact[0].msg.timeout_steps
            raise SuiteError(f"{name}: the controller missed {missed} lockstep steps (timeouts)")
        for topic, messages in window.messages.items():
            for m in messages:
                self.recorder.write(topic, m.data, m.stamp_ns, m.stamp_ns)
        # the 3-D scene of any arm: /tf_static, /tf and the markers (scene_recording), made
        # beside the next impact; the scenes made meanwhile are written now
        scene = self.worker.submit("scene", *raw_window(window))
        self.write_scenes(wait=False)
        self.recorder.add_metadata(
            f"impact/{name}",
            {
                "experiment": experiment,
                "start_ns": window.start_ns,
                "end_ns": window.end_ns,
                "h1": h1,
                "h2": h2,
                "activation": gate,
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
            "activation": gate,
            "peak_penetration_sampled": sampled if math.isfinite(sampled) else None,
            "joint_speed_growth": joint_speed_growth(window),
            "saturated_steps": sum(
                bool(m.msg.saturated) for m in window.messages["/impact_controller/state"]
            ),
        }
        rows = window_rows(window, self.arm.n, self.arm.task_axes)
        csv_path = self.csv_dir / f"{name}.csv"
        write_csv(csv_path, self.csv_header, rows)
        indices, predicted = self.predict.indices(np.asarray(q, dtype=float), h1, approach_speed)
        linear, budget = with_causes(self.worker.result(prediction), metrics.peak_penetration)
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
            counts={topic: len(msgs) for topic, msgs in window.messages.items()},
            trace_t=t.tolist(),
            trace_penetration=pen.tolist(),
            predicted_linear=linear,
            error_budget=budget,
        )
        self.runs.append(run)
        self._scenes.append((run, scene))
        self.done += 1
        self.progress(self.done, self.total, name)
        return run

    def write_scenes(self, wait: bool = True) -> None:
        """Write the 3-D scenes made so far, in the impacts' order, and add their message
        counts to the runs' (``wait``: every scene, waiting for those being made)."""
        while self._scenes and (wait or self._scenes[0][1].done()):
            run, future = self._scenes.pop(0)
            run.counts.update(write_window_scene(self.recorder, self.worker.result(future)))

    def close(self) -> None:
        """Write every scene still being made (the impacts recorded are whole), then stop the
        worker (unless it draws figures: the report stops it then)."""
        try:
            self.write_scenes()
        finally:
            if not self.figures.started:
                self.worker.close()

    def set_controller(self, **values: Any) -> None:
        """Set the controller's parameters (:meth:`SuiteClient.set_controller`), only those
        that differ from what this runner set last (the job's graph is its own: a controller
        that restarts ends the job)."""
        changed = {k: v for k, v in values.items() if self._controller.get(k, _UNSET) != v}
        if changed:
            self.client.set_controller(**changed)
            self._controller.update(changed)

    # --- shared by the experiments ----------------------------------------------------
    def baseline(self) -> np.ndarray:
        """The baseline configuration [rad] of Figs. 4–6 and the planner's comparison: the
        test posture (``test_q``: the paper's test configuration, another robot's nominal
        one) brought onto the contact point by inverse kinematics (unchanged when on it)."""
        return self._baseline.copy()

    def plan_request(
        self,
        criterion: str = "a_x",
        sweep: bool = False,
        activation: str | None = None,
        force_limit: float = 0.0,
    ) -> PlanImpact.Request:
        """A /plan_impact request for the configured wall (h1 = h2 = 1, the job's period and
        gate, or ``activation``; ``force_limit`` [N]: the safe speed's, 0 for none)."""
        cfg = self.config
        request = PlanImpact.Request()
        request.force_limit = float(force_limit)
        request.activation = activation or cfg.activation
        request.h2 = 1.0
        request.control_period = float(cfg.control_period)
        set_xyz(request.wall_normal, self.normal)
        set_xyz(request.contact_point, cfg.wall_point)
        request.criterion = criterion
        request.approach_speed = float(cfg.approach_speed)
        request.h1 = 1.0
        request.wall_stiffness = float(cfg.wall_stiffness)
        request.return_sweep = sweep
        return request


def set_xyz(vector: Any, values: Sequence[float]) -> None:
    """Write a 2-D or 3-D vector into a geometry_msgs Point or Vector3 (z = 0 for a 2-D one)."""
    vector.x, vector.y, vector.z = [*map(float, values), 0.0][:3]


def _step_time(value: float, start: float) -> float:
    """A ContactState time [s] on the window's clock; NaN for the message's "none" (NaN)."""
    return value - start


def joint_speed_growth(window: ImpactWindow, samples: int = 10) -> float:
    """max |θ̇| over the window's last ``samples`` joint states / over its first ones: < 1 when
    the motion dies out, ≫ 1 when the loop is unstable."""
    speeds = [max(map(abs, m.msg.velocity), default=0.0) for m in window.messages["/joint_states"]]
    if len(speeds) < 2 * samples or max(speeds[:samples]) == 0.0:
        return math.nan
    return max(speeds[-samples:]) / max(speeds[:samples])
