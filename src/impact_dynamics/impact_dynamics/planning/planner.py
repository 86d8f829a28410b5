"""The impact planner: one class for every arm, the self-motion explored by one mechanism.

An impact planner (paper Section 4.3) answers a request — contact point p [m], wall normal n,
criterion, approach speed v₀ [m/s], h1 (eq. 18), wall stiffness K_e [N/m], optionally a force
limit F_max [N] — with the configuration on the self-motion of p best for the criterion
(eqs. 33–37). :class:`ImpactPlanner` holds the settings, checks the request once
(:func:`.plan_request.check_request`) into a :class:`.plan_request.PlanRequest`, hands it to
its mechanism (``explore``) and, for a force limit, adds the safe speed to the answer
(:func:`.impact_plan.with_safe_speed`).

The mechanism is chosen from the maths by the one entry, :func:`.planner_choice.impact_planner`
(r = n − d: the closed form of :mod:`.closed_form_search` for a planar 3R, the traced curves of
:mod:`.traced_self_motion` for any other r = 1, the search of :mod:`.null_space` for r ≥ 2);
each is a function over this planner's data (:data:`Explore`), never a subclass.
Immutable and thread-safe: no Pinocchio ``data`` or cache is shared.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any, Self

import numpy as np

from ..conditions import (
    ACTIVATIONS,
    DEFAULT_ACTIVATION,
    DEFAULT_CONTACT_FORCE_THRESHOLD,
    DEFAULT_CONTROL_PERIOD,
    DEFAULT_RELEASE_TIME,
    ImpactConditions,
)
from ..model import paper
from ..model.planar_chain import PlanarChain
from ..model.serial_chain import SerialChain
from .criteria import CRITERIA
from .impact_plan import ImpactPlan, at_approach_speed, with_safe_speed
from .plan_request import (
    DEFAULT_CRITERION,
    PLANNING_MAX_CONDITION,
    PlanningError,
    PlanRequest,
    check_request,
    checked_force_limit,
)

if TYPE_CHECKING:
    from ..model.arm import ArmModel
    from .point_memo import PointMemo

#: A mechanism: the exploration of the self-motion for a checked request of
#: :meth:`ImpactPlanner.plan` (the planner, the request, ``return_sweep``, and the options
#: ``h2``, ``control_period`` and, for the starts-based ones, ``starts``).
Explore = Callable[..., ImpactPlan]


@dataclass(frozen=True, kw_only=True)
class ImpactPlanner:
    """The impact planner of one arm (see the module); build it with
    :func:`.planner_choice.impact_planner`.

    Attributes:
        arm: the arm model (also the prediction's: the path model, gravity included).
        chain: its batched H and J (:class:`.serial_chain.SerialChain`).
        planar: its 3R closed forms when it is a planar 3R (d = 2, n = 3), else None.
        mechanism: ``closed_form``, ``traced`` or ``searched`` (:data:`.planner_choice.MECHANISMS`).
        explore: that mechanism's function.
        kd: diagonal of K_D [N m s/rad].
        lower_limits, upper_limits: joint limits of the search [rad] (the URDF's less a margin).
        max_condition: configurations with cond(J H⁻¹ Jᵀ) above it count as singular.
        nominal: an extra start of a starts-based mechanism (the nominal configuration), or None.
        samples: closed form: grid samples per branch over a full turn of φ.
        tolerance: closed form: refinement tolerance on φ [rad]; traced: on the curve
            parameter [rad].
        candidates: closed form and traced: local maxima of the samples refined.
        starts, seed: traced and searched: scrambled-Sobol starts per call, their scrambling.
        step: traced: largest step along a curve [rad].
        refine, polish, iterations: searched: rows kept after the screening, rows polished by
            Newton steps, quasi-Newton steps (Newton: four times as many).
        torque_limit: the controller's torque limits [N m] the prediction saturates with
            (None: no limit).
        contact_force_threshold, release_time: the controller's gate [N], [s].
    """

    arm: ArmModel = field(compare=False, repr=False)
    chain: SerialChain = field(compare=False, repr=False)
    planar: PlanarChain | None = field(compare=False, repr=False)
    mechanism: str
    explore: Explore = field(compare=False, repr=False)
    kd: tuple[float, ...]
    lower_limits: tuple[float, ...]
    upper_limits: tuple[float, ...]
    max_condition: float = PLANNING_MAX_CONDITION
    nominal: tuple[float, ...] | None = None
    samples: int
    tolerance: float
    candidates: int
    starts: int
    seed: int = 0
    step: float
    refine: int
    polish: int
    iterations: int
    torque_limit: tuple[float, ...] | None = None
    contact_force_threshold: float = DEFAULT_CONTACT_FORCE_THRESHOLD
    release_time: float = DEFAULT_RELEASE_TIME

    def __post_init__(self) -> None:
        """Check the settings (also those :meth:`with_settings` changes).

        Raises:
            ValueError: naming the first bad setting.
        """
        kd = np.asarray(self.kd, dtype=float)
        n = self.arm.n
        if kd.shape != (n,) or not np.all(np.isfinite(kd)) or np.any(kd <= 0):
            raise ValueError(f"kd must be {n} finite values > 0, got {self.kd!r}")
        object.__setattr__(self, "kd", tuple(float(k) for k in kd))
        if not self.max_condition > 1.0:
            raise ValueError(f"max_condition must be > 1, got {self.max_condition}")
        if self.samples < 16:
            raise ValueError(f"samples must be >= 16, got {self.samples}")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise ValueError(f"tolerance must be > 0, got {self.tolerance}")
        if not (math.isfinite(self.step) and 0.0 < self.step <= 0.5):
            raise ValueError(f"step must be in (0, 0.5] rad, got {self.step}")
        counts = ("candidates", "starts", "refine", "polish", "iterations")
        for name in counts:
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")

    @property
    def dims(self) -> int:
        """Task dimension d (2: planar, 3: spatial)."""
        return self.arm.m

    @property
    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The search's joint limits (lower, upper) [rad] as arrays."""
        return np.asarray(self.lower_limits), np.asarray(self.upper_limits)

    def plan(
        self,
        contact_point: np.ndarray,
        wall_normal: np.ndarray,
        *,
        criterion: str = DEFAULT_CRITERION,
        approach_speed: float = paper.APPROACH_SPEED,
        h1: float = paper.H1,
        wall_stiffness: float = paper.WALL_STIFFNESS,
        return_sweep: bool = False,
        activation: str = "",
        contact_phase: float = 0.0,
        force_limit: float = math.nan,
        body_mass: float = math.inf,
        **options: float | None,
    ) -> ImpactPlan:
        """The configuration on the self-motion of ``contact_point`` best for ``criterion``.

        Args:
            contact_point: the point the tip touches [m]: (x, y) or (x, y, z≈0) for a planar
                arm, (x, y, z) for a spatial one.
            wall_normal: the wall's outward normal n (toward the arm), any length > 0 (in the
                x–y plane for a planar arm); the impact direction is u = −n/|n|.
            criterion: a key of :data:`.plan_request.CRITERIA` ("" means ``a_x``).
            approach_speed: v₀ ≥ 0 along u [m/s].
            h1: net damping scale > 0 (eq. 18).
            wall_stiffness: K_e > 0 [N/m]. (The defaults are the paper's, :mod:`.paper`.)
            return_sweep: include the searched samples in the answer (:attr:`ImpactPlan.sweep`).
            activation: the controller's gate the prediction is for: ``on_contact`` (empty:
                the controller's default) or ``always``.
            contact_phase: the contact onset's phase φ ∈ [0, 1) in the control period (0: at
                a sample, the worst case and the suite simulator's).
            force_limit: F_max [N] (NaN: none): the answer then carries the fastest approach
                whose predicted peak force stays at most F_max (:attr:`ImpactPlan.safe_speed`)
                and ISO/TS 15066's effective-mass speed; criterion ``max_approach_speed`` needs
                it.
            body_mass: the body region's mass [kg] of the effective-mass speed (inf: a fixed
                wall).
            options: the mechanism's own: ``h2`` and ``control_period`` (also the prediction's
                conditions), and ``starts`` of this call for a starts-based one.

        Raises:
            PlanningError: bad input, an unreachable point, or no valid configuration.
        """
        point, u = check_request(
            contact_point, wall_normal, criterion, approach_speed, h1, wall_stiffness, self.dims
        )
        criterion = criterion or DEFAULT_CRITERION
        checked_force_limit(force_limit, body_mass, criterion)
        conditions = self.conditions(
            h1, wall_stiffness, approach_speed, activation, contact_phase, options
        ).with_values(force_limit=float(force_limit))
        return self._planned(point, u, criterion, conditions, body_mass, return_sweep, options)

    def plan_for(
        self,
        contact_point: np.ndarray,
        wall_normal: np.ndarray,
        conditions: ImpactConditions,
        *,
        criterion: str = DEFAULT_CRITERION,
        body_mass: float = math.inf,
        return_sweep: bool = False,
        starts: int | None = None,
        memo: PointMemo | None = None,
    ) -> ImpactPlan:
        """:meth:`plan` for an impact's conditions record (the job's, the study's:
        :class:`~impact_dynamics.conditions.ImpactConditions`): its wall and approach, its law
        (h1, h2, K_D), control period, gate and onset phase, torque limits and F_max [N] (NaN:
        none). K_D left out (None) is the planner's; the record's gravity must be the arm's.
        ``memo``: a :class:`.point_memo.PointMemo` the caller keeps for its plans at this
        contact point (each criterion's, say): what they share is computed once, and each
        plan is the one it would be without it.

        Raises:
            PlanningError: as :meth:`plan`; a record whose gravity is not the arm's.
        """
        c = conditions
        point, u = check_request(
            contact_point, wall_normal, criterion, c.approach_speed, c.h1, c.wall_stiffness,
            self.dims,
        )  # fmt: skip
        criterion = criterion or DEFAULT_CRITERION
        checked_force_limit(c.force_limit, body_mass, criterion)
        gravity = tuple(float(g) for g in self.arm.model.gravity.linear)
        if tuple(c.gravity) != gravity:
            raise PlanningError(
                f"the conditions' gravity {list(c.gravity)} is not the planner's arm's "
                f"{list(gravity)}: load the arm with the same gravity"
            )
        controller = {
            "kd": self.kd if c.kd is None else c.kd,
            "torque_limit": c.torque_limit,
            "contact_force_threshold": c.contact_force_threshold,
            "release_time": c.release_time,
        }
        planner = self
        if any(getattr(self, key) != value for key, value in controller.items()):
            planner = self.with_settings(**controller)  # the record's controller
        options: dict[str, Any] = {"h2": c.h2, "control_period": c.control_period}
        if starts is not None:
            options["starts"] = starts
        if memo is not None:
            options["memo"] = memo
        conditions = c.with_values(kd=planner.kd)
        return planner._planned(point, u, criterion, conditions, body_mass, return_sweep, options)

    def _planned(
        self,
        point: np.ndarray,
        u: np.ndarray,
        criterion: str,
        conditions: ImpactConditions,
        body_mass: float,
        return_sweep: bool,
        options: dict[str, Any],
    ) -> ImpactPlan:
        """The plan of a checked request (the point, u, the criterion, the conditions with
        F_max): the mechanism's answer, with its safe speed for a force limit."""
        request = PlanRequest(
            point=point,
            u=u,
            criterion=criterion,
            conditions=conditions.with_values(joint_speed_limits=self._joint_limits()),
        )
        plan = self.explore(self, request, return_sweep, **options)
        force_limit = conditions.force_limit
        if math.isnan(force_limit):
            return plan
        return self._fastest(request, plan, force_limit, body_mass, return_sweep, options)

    def _fastest(
        self,
        request: PlanRequest,
        plan: ImpactPlan,
        force_limit: float,
        body_mass: float,
        return_sweep: bool,
        options: dict[str, Any],
    ) -> ImpactPlan:
        """``plan`` with its safe speed for ``force_limit`` [N]; for ``max_approach_speed`` the
        self-motion searched again at that speed (a saturated arm's ranking depends on it), the
        faster answer kept, its value the safe speed [m/s].

        Raises:
            PlanningError: no sampled model (a control period of 0), or it refuses the answer.
        """
        if not request.conditions.held:
            raise PlanningError(
                "force_limit needs the sampled model of the arm (a control period > 0)"
            )
        u, conditions, arm = request.u, request.conditions, self.arm
        try:
            plan = with_safe_speed(plan, arm, u, conditions, force_limit, body_mass)
            assert plan.safe_speed is not None
            speed = plan.safe_speed.speed
            if CRITERIA[request.criterion].needs_force_limit and math.isfinite(speed):
                at_speed = replace(request, conditions=conditions.with_values(approach_speed=speed))
                again = self.explore(self, at_speed, return_sweep, **options)
                again = with_safe_speed(
                    at_approach_speed(again, arm, u, conditions),
                    arm,
                    u,
                    conditions,
                    force_limit,
                    body_mass,
                )
                assert again.safe_speed is not None
                if again.safe_speed.speed > speed:
                    plan = again
        except ValueError as exc:
            raise PlanningError(f"force_limit: no safe speed at the answer: {exc}") from exc
        assert plan.safe_speed is not None
        if CRITERIA[request.criterion].needs_force_limit:
            plan = replace(plan, criterion_value=plan.safe_speed.speed)
        return plan

    def _joint_limits(self) -> tuple[float, ...]:
        """The arm's joint speed limits [rad/s] (non-finite or 0: none)."""
        limits = np.asarray(self.arm.velocity_limits, dtype=float)
        return tuple(float(v) if math.isfinite(v) and v > 0 else math.inf for v in limits)

    def conditions(
        self,
        h1: float,
        wall_stiffness: float,
        approach_speed: float,
        activation: str,
        contact_phase: float,
        options: dict[str, float | None],
    ) -> ImpactConditions:
        """The impact's conditions of a request: its numbers (checked already), its gate and
        the planner's controller settings (K_D, torque limits, gate, the arm's gravity).

        Raises:
            PlanningError: an unknown activation or a phase outside [0, 1).
        """
        activation = activation or DEFAULT_ACTIVATION
        if activation not in ACTIVATIONS:
            raise PlanningError(
                f"activation: unknown {activation!r}; expected one of {', '.join(ACTIVATIONS)} "
                "(empty means on_contact, the controller's default)"
            )
        if not (math.isfinite(contact_phase) and 0.0 <= contact_phase < 1.0):
            raise PlanningError(f"contact_phase must be in [0, 1), got {contact_phase!r}")
        gravity = tuple(float(g) for g in self.arm.model.gravity.linear)
        h2 = options.get("h2")
        period = options.get("control_period")
        try:
            return ImpactConditions(
                h1=float(h1),
                wall_stiffness=float(wall_stiffness),
                approach_speed=float(approach_speed),
                h2=1.0 if h2 is None else float(h2),
                kd=self.kd,
                control_period=DEFAULT_CONTROL_PERIOD if period is None else float(period),
                torque_limit=self.torque_limit,
                activation=activation,
                contact_force_threshold=self.contact_force_threshold,
                release_time=self.release_time,
                contact_phase=float(contact_phase),
                gravity=gravity,  # type: ignore[arg-type]
            )
        except ValueError as exc:  # h2 or the period (named by the record's check)
            raise PlanningError(str(exc)) from exc

    def with_settings(self, **values: Any) -> Self:
        """This planner with those of ``values`` that are its settings changed (``kd``,
        ``max_condition``, ``samples``, ``tolerance``, ``starts``, the controller's, …; each
        mechanism reads its own); the others are ignored. The arm and the mechanism stay.

        Raises:
            ValueError: a bad setting (:meth:`__post_init__`).
        """
        fixed = {"arm", "chain", "planar", "mechanism", "explore"}
        own = {f.name for f in fields(self)} - fixed
        return replace(self, **{k: v for k, v in values.items() if k in own})

    def admissible(self, q: np.ndarray, condition: np.ndarray) -> np.ndarray:
        """Rows of q (N×n) [rad] inside the search's joint limits whose cond(J H⁻¹ Jᵀ)
        (``condition``, N) is at most ``max_condition``: the candidates before the indices'
        finiteness (:meth:`.IndicesBatch.finite`)."""
        lower, upper = self.limits
        inside = np.all((q >= lower) & (q <= upper), axis=1)
        return inside & (condition <= self.max_condition)
