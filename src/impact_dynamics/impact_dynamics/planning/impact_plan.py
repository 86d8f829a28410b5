"""A planner's answer: the chosen configuration, its impact indices and the optional sweep.

Both impact planners (:mod:`.self_motion`, :mod:`.null_space`) answer with an
:class:`ImpactPlan` (the n-joint planner with its subclass :class:`NullSpacePlan`):
the joint angles q [rad] and net-only approach rates dq = J_H⁺ (v₀ u) [rad/s] (eq. 30), the
indices of eqs. 15 and 33–37 there, and the 1-D model's prediction (eq. 35). With a sweep they
add the samples they searched (:class:`SelfMotionSweep`, for the paper's Figures 7 and 8), built
by :func:`with_sweep`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TypeVar

import numpy as np

from ..linear.sampled_impact import SampledImpactModel
from ..linear.sampled_simulation import LinearImpact
from ..linear.sampled_stability import StabilityLimit, stable_h1_limit
from ..measures.impact_1d import ImpactPrediction
from ..measures.indices import ImpactConditions, IndicesBatch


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
        linear: the sampled linear model's impact at q (h1, h2, control period of the plan).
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
    kd: np.ndarray,
    conditions: ImpactConditions,
    *,
    h2: float,
    control_period: float,
) -> tuple[LinearImpact | None, StabilityLimit]:
    """What every planner's answer reports from the sampled linear model at its configuration
    (H n×n [kg m²], J m×n [m/rad], u m): the impact (None for approach speed 0) and the h1
    limit of the sampled loop (h2, K_D, the wall, ``control_period`` [s])."""
    model = SampledImpactModel.from_matrices(
        H,
        J,
        u,
        kd,
        h1=conditions.h1,
        h2=h2,
        wall_stiffness=conditions.wall_stiffness,
        period=control_period,
    )
    speed = conditions.approach_speed
    linear = model.simulate(approach_speed=speed) if speed > 0 else None
    return linear, stable_h1_limit(model, tolerance=1e-5)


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
