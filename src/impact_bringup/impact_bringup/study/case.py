"""One case of a study: plan at a contact point, simulate there and at the nominal posture.

For a :class:`~impact_bringup.study.surface.StudyPoint` (contact point p [m], outward normal n)
:func:`run_case` does, in one process and without DDS, what the main job does through its nodes:

1. plans with :func:`impact_dynamics.planning.planner_choice.impact_planner` for each of the
   study's criteria (``a_x``: the largest effective damping, eq. 35; ``peak_penetration``: the
   least penetration the sampled linear model predicts), as the planner node answers
   ``/plan_impact``;
2. takes the nominal configuration: the inverse kinematics of the user's posture onto p
   (:func:`impact_dynamics.planning.contact_configuration.onto_contact_point`, joint limits less
   ``LIMIT_MARGIN``), what a user without the planner would do;
3. simulates each of them with the net-only approach (eq. 30) in lockstep with the controller's
   law (:func:`impact_bringup.study.lockstep_impact.lockstep_impact`), and records per configuration
   a_x [1/s], the 1-D (eq. 35) and linear-model predicted peaks [m], the simulated peak [m] and
   force [N], the contact duration [s], the sampled loop's stability margin h1_limit / h1 and
   the saturated cycles, or why it was skipped; and the gain 1 − peak / nominal peak.

Everything a case needs is built once per process from the :class:`StudySpec`
(:func:`case_runner`, cached), so cases are independent tasks for any engine.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from impact_bringup.prediction import ImpactPredictor
from impact_bringup.study.lockstep_impact import lockstep_impact
from impact_bringup.study.surface import StudyPoint
from impact_control.law import ContactGate, ImpactControlLaw
from impact_dynamics import paper
from impact_dynamics.conditions import ImpactConditions
from impact_dynamics.linear.safe_speed import effective_mass_speed, max_approach_speed
from impact_dynamics.model.robots import load_robot
from impact_dynamics.planning.contact_configuration import onto_contact_point
from impact_dynamics.planning.null_space import DEFAULT_STARTS
from impact_dynamics.planning.plan_request import PlanningError
from impact_dynamics.planning.planner_choice import impact_planner
from impact_dynamics.planning.point_memo import PointMemo
from impact_sim.contact import Wall
from impact_sim.stepper import Stepper

#: What a planned configuration is called in the table's columns, per criterion (the last
#: needs a force limit).
CRITERIA = ("a_x", "peak_penetration", "max_approach_speed")
#: The criteria a study plans by default (with a force limit, the fastest approach too).
DEFAULT_CRITERIA = ("a_x", "peak_penetration")
#: The per-configuration columns (each prefixed with ``plan_<criterion>_`` or ``nominal_``).
MEASURES = (
    "a_x",
    "predicted_1d",
    "predicted_linear",
    "simulated_peak",
    "peak_force",
    "contact_duration",
    "stability_margin",
    "saturated_steps",
    "max_speed",
    "max_speed_limited_by",
    "max_speed_effective_mass",
    "reason",
    "q",
)


@dataclass(frozen=True)
class StudySpec:
    """What every case of a study shares (SI units, radians); hashable and picklable.

    Attributes:
        robot: a key of :data:`impact_dynamics.model.robots.ROBOTS`; urdf_path, tip_frame:
            another arm instead ("": the robot's own).
        posture: the user's posture for the nominal configuration [rad] (empty: the robot's
            nominal one).
        criteria: the planner's criteria, a subset of :data:`CRITERIA`.
        kd: K_D's diagonal [N m s/rad] (empty: the robot's); h1, h2: the law's scales
            (eqs. 18, 19).
        approach_speed: v₀ [m/s]; wall_stiffness: K_e [N/m]; control_period: the lockstep
            period [s]; substep: the RK4 step [s]; duration: the simulated window [s].
        starts: starts of a searched self-motion (the planner node's ``starts``).
        activation: the controller's gate (``always``, as the job's, or ``on_contact``).
        gravity: gravity in the world [m/s²], compensated by the controller (None: the
            robot's job gravity, −z for the Panda).
        force_limit: F_max [N] of the safe approach speed (NaN: none): each configuration's
            ``max_speed`` [m/s] (:attr:`impact_dynamics.planning.impact_plan.ImpactPlan.
            safe_speed`) and the speed gains over the nominal posture.
        body_mass: the body region's mass [kg] of the effective-mass speed (inf: a fixed wall).
    """

    robot: str = "panda"
    urdf_path: str = ""
    tip_frame: str = ""
    posture: tuple[float, ...] = ()
    criteria: tuple[str, ...] = DEFAULT_CRITERIA
    kd: tuple[float, ...] = ()
    h1: float = paper.H1
    h2: float = 1.0
    approach_speed: float = paper.APPROACH_SPEED
    wall_stiffness: float = paper.WALL_STIFFNESS
    control_period: float = 1e-3
    substep: float = 1e-4
    duration: float = 0.1
    starts: int = DEFAULT_STARTS
    activation: str = "always"
    gravity: tuple[float, float, float] | None = None
    force_limit: float = math.nan
    body_mass: float = math.inf

    def key(self) -> str:
        """A digest of every field: two studies share results only when their keys match."""
        text = json.dumps(asdict(self), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def labels(self) -> tuple[str, ...]:
        """The configurations of a case: ``plan_<criterion>`` for each criterion, ``nominal``."""
        return (*(f"plan_{c}" for c in self.criteria), "nominal")

    def columns(self) -> tuple[str, ...]:
        """The table's columns, in order."""
        point = ("case", "index", "i", "j", "u", "v", "x", "y", "z", "nx", "ny", "nz")
        per = tuple(f"{label}_{m}" for label in self.labels() for m in MEASURES)
        gains = tuple(f"gain_{c}" for c in self.criteria)
        speed_gains = tuple(f"speed_gain_{c}" for c in self.criteria)
        return (*point, "status", "reason", *per, *gains, *speed_gains)


class CaseRunner:
    """The arm, planner, law and gate of a study, built once per process (a stepper per impact).

    Not thread-safe (the steppers and the law share the arm's Pinocchio scratch data); one per
    process.
    """

    def __init__(self, spec: StudySpec) -> None:
        unknown = [c for c in spec.criteria if c not in CRITERIA]
        if unknown or not spec.criteria:
            raise ValueError(f"criteria must be among {CRITERIA}, got {list(spec.criteria)}")
        if "max_approach_speed" in spec.criteria and math.isnan(spec.force_limit):
            raise ValueError("criterion max_approach_speed needs a force limit")
        loaded = load_robot(spec.robot, urdf_path=spec.urdf_path, tip_frame=spec.tip_frame)
        gravity = loaded.description.job_gravity if spec.gravity is None else spec.gravity
        self.spec = spec
        # the arm under the study's gravity: the simulation's, the law's compensation, the
        # planner's and the predictions'
        self.arm = arm = loaded.arm.with_gravity(gravity)
        self.posture = np.asarray(spec.posture or loaded.description.nominal_q, dtype=float)
        if self.posture.shape != (arm.n,):
            raise ValueError(f"the posture needs {arm.n} joint angles, got {self.posture.size}")
        kd = np.asarray(spec.kd or loaded.description.kd, dtype=float)
        limits = tuple(float(v) for v in arm.effort_limits)
        self.planner = impact_planner(
            arm, kd, nominal=self.posture, starts=spec.starts
        ).with_settings(torque_limit=limits)
        # one record of the impacts' conditions: the controller the job runs (its gains, the
        # URDF's torque limits, its gate, its gravity compensation), the wall, the approach
        self.conditions = c = ImpactConditions(
            h1=spec.h1,
            wall_stiffness=spec.wall_stiffness,
            approach_speed=spec.approach_speed,
            h2=spec.h2,
            kd=tuple(kd.tolist()),
            control_period=spec.control_period,
            torque_limit=limits,
            activation=spec.activation,
            gravity=tuple(float(g) for g in gravity),  # type: ignore[arg-type]
            force_limit=spec.force_limit,
        )
        self.law = ImpactControlLaw(arm, kd=kd, h1=c.h1, h2=c.h2, torque_limit=limits)
        self.gate = ContactGate(c.activation, c.contact_force_threshold, c.release_time)

    def run(self, point: StudyPoint) -> dict[str, Any]:
        """The table row of one point (see the module); never raises for a bad point."""
        spec, m = self.spec, self.arm.m
        row: dict[str, Any] = {
            "case": point.case_id,
            "index": point.index,
            "i": point.i,
            "j": point.j,
            "u": point.u,
            "v": point.v,
            **dict(zip(("x", "y", "z"), [*point.point, math.nan][:3], strict=True)),
            **dict(zip(("nx", "ny", "nz"), [*point.normal, math.nan][:3], strict=True)),
        }
        if point.problem or len(point.point) != m:
            reason = point.problem or f"the point needs {m} coordinates, got {len(point.point)}"
            return {**row, "status": "skipped", "reason": reason}
        p, n = np.asarray(point.point), np.asarray(point.normal)
        try:
            wall = Wall(tuple(p), tuple(n), spec.wall_stiffness)
        except ValueError as exc:  # e.g. a point beyond the simulator's ±1e6 m
            return {**row, "status": "skipped", "reason": f"no wall there: {exc}"}
        predictor = ImpactPredictor(self.arm, n, self.conditions, spec.duration)
        results: dict[str, dict[str, Any]] = {}
        memo = PointMemo()  # the criteria's plans share the starts on p and their screening
        for criterion in spec.criteria:
            try:
                plan = self.planner.plan_for(
                    p, n, self.conditions, criterion=criterion, body_mass=spec.body_mass,
                    memo=memo,
                )  # fmt: skip
            except PlanningError as exc:
                results[f"plan_{criterion}"] = {"reason": f"no plan: {exc}"}
                continue
            linear = plan.linear.peak_penetration if plan.linear is not None else math.nan
            margin = plan.stability.margin() if plan.stability is not None else math.nan
            safe = plan.safe_speed
            results[f"plan_{criterion}"] = {
                "a_x": plan.a_x,
                "predicted_1d": plan.prediction.peak_penetration,
                "predicted_linear": linear,
                "stability_margin": margin,
                **self._simulate(plan.q, wall),
            }
            if safe is not None:
                results[f"plan_{criterion}"].update(
                    max_speed=safe.speed,
                    max_speed_limited_by=safe.limited_by,
                    max_speed_effective_mass=plan.safe_speed_effective_mass,
                )
        results["nominal"] = self._nominal(p, predictor, wall)
        for label, values in results.items():
            row.update({f"{label}_{k}": v for k, v in values.items()})
        nominal_peak = results["nominal"].get("simulated_peak", math.nan)
        nominal_speed = results["nominal"].get("max_speed", math.nan)
        for criterion in spec.criteria:
            peak = results[f"plan_{criterion}"].get("simulated_peak", math.nan)
            row[f"gain_{criterion}"] = 1.0 - peak / nominal_peak
            speed = results[f"plan_{criterion}"].get("max_speed", math.nan)
            row[f"speed_gain_{criterion}"] = speed / nominal_speed - 1.0
        reasons = [f"{label}: {v['reason']}" for label, v in results.items() if v.get("reason")]
        planned = [f"plan_{c}" for c in spec.criteria]
        if all("simulated_peak" not in results[label] for label in planned):
            status = "skipped"
        else:
            status = "partial" if reasons else "ok"
        return {**row, "status": status, "reason": "; ".join(reasons)}

    def _nominal(self, p: np.ndarray, predictor: ImpactPredictor, wall: Wall) -> dict[str, Any]:
        """The nominal configuration's indices, predictions and simulated impact."""
        try:
            q = onto_contact_point(self.arm, self.posture, p)
        except ValueError as exc:
            return {"reason": f"unreachable from the posture: {exc}"}
        indices, predicted = predictor.indices(q, self.spec.h1)
        linear, _ = predictor.linear_prediction(q, self.spec.h1, self.spec.h2, math.nan)
        try:
            margin = predictor.stability_limit(q, self.spec.h2).margin(self.spec.h1)
        except ValueError:
            margin = math.nan
        values = {
            "a_x": indices["a_x"],
            "predicted_1d": predicted.get("peak_penetration", math.nan),
            "predicted_linear": linear.get("peak_penetration", math.nan),
            "stability_margin": margin,
            **self._simulate(q, wall),
        }
        spec = self.spec
        if not math.isnan(spec.force_limit):
            try:
                model = predictor.path_model(q, spec.h1, spec.h2)
                safe = max_approach_speed(model, spec.force_limit, spec.approach_speed)
                values.update(
                    max_speed=safe.speed,
                    max_speed_limited_by=safe.limited_by,
                    max_speed_effective_mass=effective_mass_speed(
                        indices["effective_mass"],
                        spec.wall_stiffness,
                        spec.force_limit,
                        spec.body_mass,
                    ),
                )
            except ValueError as exc:
                values["reason"] = f"no safe speed: {exc}"
        return values

    def _simulate(self, q: np.ndarray, wall: Wall) -> dict[str, Any]:
        """The lockstep impact from q on ``wall`` with the net-only approach (the job's reset)."""
        values: dict[str, Any] = {"q": " ".join(repr(float(v)) for v in q)}
        spec = self.spec
        # a stepper of its own: every impact on a clock from 0, whatever ran before it in this
        # process (the float times, hence the row, do not depend on the order of the cases)
        stepper = Stepper(self.arm, wall, period=spec.control_period, substep=spec.substep)
        try:
            impact = lockstep_impact(
                stepper,
                self.law,
                self.gate,
                q,
                approach_speed=self.spec.approach_speed,
                duration=self.spec.duration,
            )
        except ValueError as exc:
            return {**values, "reason": f"not simulated: {exc}"}
        metrics = impact.metrics
        values.update(
            simulated_peak=metrics.peak_penetration,
            peak_force=metrics.peak_force,
            contact_duration=metrics.contact_duration,
            saturated_steps=impact.saturated_steps,
        )
        if impact.diverged:
            values["reason"] = impact.diverged
        return values


@functools.lru_cache(maxsize=4)
def case_runner(spec: StudySpec) -> CaseRunner:
    """This process's :class:`CaseRunner` for ``spec`` (built on its first case)."""
    return CaseRunner(spec)


def run_case(spec: StudySpec, point: StudyPoint) -> dict[str, Any]:
    """The table row of ``point`` in the study ``spec``: the task every engine runs."""
    return case_runner(spec).run(point)
