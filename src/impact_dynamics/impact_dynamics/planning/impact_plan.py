"""A planner's answer: the chosen configuration, its impact indices and the optional sweep.

Every mechanism of the impact planner answers with an :class:`ImpactPlan` (the closed form,
:mod:`.closed_form_search`) or its subclass :class:`NullSpacePlan` (the traced and searched
ones, :mod:`.chain_search`):
the joint angles q [rad] and net-only approach rates dq = J_H⁺ (v₀ u) [rad/s] (eq. 30), the
indices of eqs. 15 and 33–37 there, and the 1-D model's prediction (eq. 35). With a sweep they
add the samples they searched (:class:`SelfMotionSweep`, for the paper's Figures 7 and 8), built
by :func:`with_sweep`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from ..law.operational import operational_inertia
from ..linear.path_impact import PathImpactModel
from ..linear.safe_speed import SafeSpeed, effective_mass_speed, max_approach_speed
from ..linear.sampled_impact import SampledImpactModel
from ..linear.sampled_simulation import LinearImpact
from ..linear.sampled_stability import StabilityLimit, stable_h1_limit
from ..measures.impact_1d import ImpactPrediction, predict_impact
from ..measures.indices import ImpactConditions, IndicesBatch

if TYPE_CHECKING:
    from ..model.arm import ArmModel


@dataclass(frozen=True)
class SelfMotionSweep:
    """The valid grid samples of the self-motion (for the paper's Figures 7 and 8).

    Attributes (arrays of equal length, in the sweep's order along the self-motion: by branch
    and angle φ for a traced self-motion, by a_x for a searched one): link_angle φ [rad],
    branch (±1; 0 for a searched self-motion), wall_angle [rad], a_x [1/s], k_x_over_m_x
    [1/s], effective_mass [kg] (free), peak_penetration [m], configurations (N×n) [rad].
    """

    link_angle: np.ndarray
    branch: np.ndarray
    wall_angle: np.ndarray
    a_x: np.ndarray
    k_x_over_m_x: np.ndarray
    effective_mass: np.ndarray
    peak_penetration: np.ndarray
    configurations: np.ndarray


@dataclass(frozen=True)
class ImpactPlan:
    """The planner's answer for one contact point and wall.

    Attributes:
        q: joint angles [rad]; dq: net-only approach rates J_H⁺ (v₀ u) [rad/s].
        branch: +1 (θ₂ > 0) or −1 (θ₂ < 0).
        link_angle: absolute angle φ of the last link [rad].
        wall_angle: angle from the impact direction u to the last link, in (−π, π] [rad].
        criterion, criterion_value: the criterion optimised and its value at q.
        a_x [1/s], c_x [1/s²], effective_mass [kg] (1/(uᵀM⁻¹u)), effective_mass_locked [kg]
            (uᵀ M u), k_x_over_m_x [1/s]: the indices at q.
        prediction: the 1-D model's peak penetration, time to peak and separation (eq. 35).
        peak_force: K_e × peak penetration [N].
        sweep: the grid samples when requested, else None.
        linear: the sampled model's impact at q for the controller as it runs (the request's
            conditions: its gate, h1, h2, period, the torque limits and gravity; see
            :func:`linear_outcome`).
        stability: the h1 limit of the sampled loop at q (its h2, K_D, wall and period).
    """

    q: np.ndarray
    dq: np.ndarray
    branch: int
    link_angle: float
    wall_angle: float
    criterion: str
    criterion_value: float
    a_x: float
    c_x: float
    effective_mass: float
    effective_mass_locked: float
    k_x_over_m_x: float
    prediction: ImpactPrediction
    peak_force: float
    sweep: SelfMotionSweep | None
    linear: LinearImpact | None = None
    stability: StabilityLimit | None = None
    #: distinct local optima the search ended on (0: the grid search does not count them)
    local_optima: int = 0
    #: with a force limit: the fastest approach whose predicted peak force stays under it
    safe_speed: SafeSpeed | None = None
    #: with a force limit: ISO/TS 15066's effective-mass speed at q [m/s] (NaN without)
    safe_speed_effective_mass: float = math.nan


PlanT = TypeVar("PlanT", bound=ImpactPlan)


def with_sweep(
    plan: PlanT,
    link_angle: np.ndarray,
    branch: np.ndarray,
    wall_angle: np.ndarray,
    ind: IndicesBatch,
    configurations: np.ndarray,
    valid: np.ndarray | None = None,
) -> PlanT:
    """``plan`` with the sweep of the samples (angles [rad], branches, configurations N×n
    [rad]) whose indices are ``ind``.

    With ``valid`` (a mask or indices) only those entries of ``ind`` are kept, in its order
    (the angles and configurations are already the kept samples', in that order).
    """

    def pick(values: np.ndarray) -> np.ndarray:
        return values if valid is None else values[valid]

    sweep = SelfMotionSweep(
        link_angle=link_angle,
        branch=branch,
        wall_angle=wall_angle,
        a_x=pick(ind.a_x),
        k_x_over_m_x=pick(ind.k_x_over_m_x),
        effective_mass=pick(ind.effective_mass),
        peak_penetration=pick(ind.peak_penetration),
        configurations=np.asarray(configurations, dtype=float),
    )
    return replace(plan, sweep=sweep)


def linear_outcome(
    H: np.ndarray,
    J: np.ndarray,
    u: np.ndarray,
    conditions: ImpactConditions,
    *,
    arm: ArmModel | None = None,
    q: np.ndarray | None = None,
) -> tuple[LinearImpact | None, StabilityLimit]:
    """What every planner's answer reports from the sampled models at its configuration q
    (H n×n [kg m²], J m×n [m/rad], u m): the impact (None for approach speed 0) and the h1
    limit of the sampled loop (h2, K_D, the wall, the control period of ``conditions``).

    The impact is the controller's as it runs (:class:`..linear.path_impact.PathImpactModel`
    for ``conditions``: the gate, the torque limits, the held gravity compensation of the
    ``arm``'s gravity, linearised at every period); without an ``arm``, or for the continuous
    law (period 0), the model linearised once at q (the law always on, no limits).
    """
    kd = conditions.kd
    if kd is None:
        raise ValueError("the conditions must give K_D")
    model = SampledImpactModel.from_matrices(
        H,
        J,
        u,
        kd,
        h1=conditions.h1,
        h2=conditions.h2,
        wall_stiffness=conditions.wall_stiffness,
        period=conditions.control_period,
    )
    speed = conditions.approach_speed
    stability = stable_h1_limit(model, tolerance=1e-5)
    if not speed > 0:
        return None, stability
    if arm is None or q is None or not conditions.held:
        return model.simulate(approach_speed=speed), stability
    # a scratch copy: the planner answers from any thread (the model is shared, read only)
    path = PathImpactModel.for_conditions(arm.scratch_copy(), q, u, conditions)
    return path.simulate(approach_speed=speed).impact, stability


def at_approach_speed(
    plan: PlanT, arm: ArmModel, u: np.ndarray, conditions: ImpactConditions
) -> PlanT:
    """``plan``, searched at another approach speed, answered at that of ``conditions``: its
    net-only approach rates J_H⁺ (v₀ u), eq. 35's prediction and the sampled model's impact
    (the sweep stays the search's)."""
    kin = arm.kinematics(plan.q)
    speed = conditions.approach_speed
    op = operational_inertia(kin.J, kin.H_inv)
    prediction = predict_impact(max(plan.a_x, 0.0), plan.c_x, speed)
    linear, _ = linear_outcome(kin.H, kin.J, u, conditions, arm=arm, q=plan.q)
    return replace(
        plan,
        dq=op.J_H_pinv @ (speed * u),
        prediction=prediction,
        peak_force=prediction.peak_force(conditions.wall_stiffness),
        linear=linear,
    )


def with_safe_speed(
    plan: PlanT,
    arm: ArmModel,
    u: np.ndarray,
    conditions: ImpactConditions,
    force_limit: float,
    body_mass: float = math.inf,
) -> PlanT:
    """``plan`` with the fastest approach whose predicted peak force stays at most
    ``force_limit`` [N] at its configuration (:func:`..linear.safe_speed.max_approach_speed`
    on the path model of ``conditions``, from their approach speed) and ISO/TS 15066's
    effective-mass speed there (``body_mass`` [kg]: the body region's, inf for a fixed wall).

    Raises:
        ValueError: the model refuses the configuration or the values.
    """
    model = PathImpactModel.for_conditions(arm.scratch_copy(), plan.q, u, conditions)
    speed = max_approach_speed(model, force_limit, conditions.approach_speed)
    baseline = effective_mass_speed(
        plan.effective_mass, conditions.wall_stiffness, force_limit, body_mass
    )
    return replace(plan, safe_speed=speed, safe_speed_effective_mass=baseline)


@dataclass(frozen=True)
class LocalOptimum:
    """One distinct local optimum found: its configuration [rad] and criterion value."""

    q: np.ndarray
    value: float


@dataclass(frozen=True)
class NullSpacePlan(ImpactPlan):
    """The n-joint planner's answer: a :class:`.impact_plan.ImpactPlan` (with the linear
    model's impact and the stability limit at q) with what the many-start search found.

    Attributes:
        q: joint angles [rad]; dq: net-only approach rates J_H⁺ (v₀ u) [rad/s].
        branch: 0 (no elbow branch for a general arm).
        link_angle: planar arm: absolute angle of the last link Σθᵢ [rad]; spatial: 0.
        wall_angle: planar: angle from u to the last link in (−π, π]; spatial: the angle
            between the tip frame's z axis and u, in [0, π] [rad].
        criterion, criterion_value: the criterion optimised and its value at q.
        a_x, c_x, effective_mass, effective_mass_locked, k_x_over_m_x: the indices at q.
        prediction, peak_force: the 1-D model's answer (eq. 35) and K_e × its peak [N].
        sweep: the local optima (one sample each) when requested, else None.
        local_optima: how many distinct local optima the search ended on.
        optima: those optima, best first.
        starts: starts that reached the contact point.
        tip_error: |tip(q) − p| [m] (Pinocchio's forward kinematics).
        curves: the curves of a traced self-motion (:mod:`.traced_self_motion`; 0: searched).
    """

    optima: tuple[LocalOptimum, ...] = ()
    starts: int = 0
    tip_error: float = 0.0
    curves: int = 0
