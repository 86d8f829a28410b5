"""The closed-form mechanism of the impact planner: the planar 3R's self-motion (Section 4.3).

For a fixed contact point p a planar 3R arm (d = 2, n = 3: the paper's) has a one-dimensional
self-motion per elbow branch, parameterised by the last link's absolute angle φ [rad]
(:meth:`.planar_chain.PlanarChain.inverse`). Along it the
configuration indices of eqs. 33–37 change; the planner returns the configuration that is best
for one criterion:

- ``a_x`` (max): effective damping uᵀ A u, A = h1 J H⁻¹ K_D J_H⁺ (eqs. 33–35) [1/s];
- ``k_x_over_m_x`` (max): (uᵀ K_T u)/(uᵀ M u) with K_T = (J K_D⁻¹ Jᵀ)⁻¹ (eqs. 36–37) [1/s];
- ``effective_mass`` (min): the mass a frictionless wall feels, 1/(uᵀ M⁻¹ u) [kg];
- ``peak_penetration`` (min): the peak penetration [m] of the sampled linear impact model
  (:mod:`.sampled_impact`: joint space at the configuration, the controller's torque held over
  each control period, null motion and sliding kept), for h1, h2 and the control period of the
  request; the paper's eq. 35 (ẍ + a_x ẋ + c_x x = 0) is still reported beside it.

u = −n is the impact direction for the wall's outward normal n.

The search is global: a dense grid over every reachable φ interval of both branches (singular
and joint-limit-violating samples excluded), then a refinement of the best local
maxima of the grid to ``tolerance`` (default 1e-6 rad) by a section search run for all
candidates at once (:func:`.section_search.section_maximise`).

Speed comes from batch evaluation: the inverse kinematics
(:meth:`.PlanarChain.inverse_batch`), H and J (:meth:`.PlanarChain.kinematics_batch`) and the
indices
(:func:`.indices.indices_batch`) of many samples in one numpy pass each. The values reported for
the chosen configuration are recomputed at that one configuration
(:func:`.indices.configuration_indices`, :func:`.impact_1d.predict_impact`).

The request is checked, and ``plan`` entered, in :mod:`.planner` (the criteria and ranges are
:mod:`.plan_request`'s); the answer is an :class:`.impact_plan.ImpactPlan`. Functions over the
planner's data (:class:`.planner.ImpactPlanner`: ``planar``, ``samples``, ``tolerance``,
``candidates``); its joint limits are the URDF's (the paper arm's ±π). Everything here is pure
and thread-safe: no Pinocchio ``data`` is shared, only immutable arrays. The traced mechanism
finds the same optimum on the paper arm (test_traced_self_motion), 9–17× slower (bench_planner).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..law.operational import SingularConfigurationError
from ..linear.sampled_simulation import BatchGate, peak_penetration_sampled_batch
from ..measures.impact_1d import predict_impact
from ..measures.indices import (
    PAPER_CONDITIONS,
    ImpactConditions,
    IndicesBatch,
    configuration_indices,
    indices_batch,
)
from ..model.planar_chain import PlanarChain, UnreachableError, wrap_angle
from .criteria import CRITERIA
from .impact_plan import ImpactPlan, linear_outcome, with_sweep
from .plan_request import PlanningError, PlanRequest, check_sampled_settings, criterion_score
from .section_search import SECTION_POINTS, section_maximise

if TYPE_CHECKING:
    from .planner import ImpactPlanner
    from .point_memo import PointMemo

#: Default number of grid samples per branch over a full turn of φ.
DEFAULT_SAMPLES = 720
#: Default refinement tolerance on φ [rad].
DEFAULT_TOLERANCE = 1e-6
#: Grid local maxima refined per call.
DEFAULT_CANDIDATES = 4


def _chain(planner: ImpactPlanner) -> PlanarChain:
    """The planner's 3R closed forms (:func:`.planar_chain.planar_3r`).

    Raises:
        ValueError: the arm has none.
    """
    if planner.planar is None:
        raise ValueError("the closed-form self-motion needs a planar 3R arm")
    return planner.planar


def evaluate(
    planner: ImpactPlanner,
    point: np.ndarray,
    u: np.ndarray,
    link_angle: np.ndarray,
    branch: np.ndarray,
    conditions: ImpactConditions = PAPER_CONDITIONS,
    *,
    h2: float = 1.0,
    control_period: float = 1e-3,
    linear: bool = False,
) -> tuple[np.ndarray, IndicesBatch, np.ndarray]:
    """Configurations, indices and validity of samples (φ [rad], branch ±1) of the self-motion.

    A sample is valid when its wrist is reachable, it is inside the joint limits, it is not
    singular (cond(J H⁻¹ Jᵀ) ≤ ``max_condition``) and every index is finite. With
    ``linear`` the indices' ``peak_penetration`` is the sampled linear model's (h1, h2,
    ``control_period``, the gate, limits and gravity of ``conditions``;
    :func:`.sampled_simulation.peak_penetration_sampled_batch`) instead of eq. 35's.
    """
    planar = _chain(planner)
    q, reachable = planar.inverse_batch(point, link_angle, branch)
    H, J, _ = planar.kinematics_batch(q)
    ind = indices_batch(H, J, u, np.asarray(planner.kd), conditions)
    valid = reachable & planner.admissible(q, ind.condition)
    if linear:
        penetration = np.full(valid.size, np.nan)
        gravity = planner.arm.gravity_torques(q[valid])
        penetration[valid] = peak_penetration_sampled_batch(
            H[valid],
            J[valid],
            u,
            planner.kd,
            h1=conditions.h1,
            h2=h2,
            period=control_period,
            wall_stiffness=conditions.wall_stiffness,
            approach_speed=conditions.approach_speed,
            gate=BatchGate.for_conditions(conditions, gravity),
        )
        ind = replace(ind, peak_penetration=penetration)
    return q, ind, valid & ind.finite()


def explore_closed_form(
    planner: ImpactPlanner,
    request: PlanRequest,
    return_sweep: bool,
    *,
    h2: float = 1.0,
    control_period: float = 1e-3,
    memo: PointMemo | None = None,
) -> ImpactPlan:
    """The grid and its refinement (see the module) for a request of
    :meth:`.planner.ImpactPlanner.plan`.

    Args:
        h2: null damping scale ≥ 0 (eq. 19), for the linear model and the stability limit.
        control_period: the controller's period T ≥ 0 [s] (0: the continuous law), ditto.
        memo: unused: every criterion ranks the grid's samples itself, and the whole search
            costs milliseconds (the searched mechanisms keep their starts in it).

    Raises:
        PlanningError: bad h2 / control_period, unreachable point, or no valid configuration.
    """
    check_sampled_settings(h2, control_period)
    point, u, criterion = request.point, request.u, request.criterion
    try:
        intervals = _chain(planner).link_angle_range(point)
    except UnreachableError as exc:
        raise PlanningError(f"contact_point unreachable: {exc}") from exc
    kw = {
        "conditions": request.conditions,
        "h2": h2,
        "control_period": control_period,
        "linear": CRITERIA[criterion].sampled,
    }

    # 1. the grid: both branches over every reachable interval
    segments: list[tuple[np.ndarray, int]] = []
    for lo, hi in intervals:
        count = max(16, math.ceil(planner.samples * (hi - lo) / (2.0 * math.pi)) + 1)
        phi = np.linspace(lo, hi, count)
        segments.extend((phi, b) for b in (1, -1))
    phis = np.concatenate([phi for phi, _ in segments])
    branches = np.concatenate([np.full(phi.size, b, dtype=np.int8) for phi, b in segments])
    q_grid, ind, valid = evaluate(planner, point, u, phis, branches, **kw)
    score = criterion_score(ind, valid, criterion)
    if not np.any(valid):
        raise PlanningError(
            "no valid configuration reaches contact_point: every sample of its self-motion "
            "is singular or outside the joint limits"
        )

    # 2. candidates: local maxima of the grid per segment, best first
    lows, highs, starts, cand_branch = [], [], [], []
    offset = 0
    for phi, b in segments:
        s = score[offset : offset + phi.size]
        left = np.concatenate(([-np.inf], s[:-1]))
        right = np.concatenate((s[1:], [-np.inf]))
        for i in np.flatnonzero(np.isfinite(s) & (s >= left) & (s >= right)):
            lows.append(phi[max(i - 1, 0)])
            highs.append(phi[min(i + 1, phi.size - 1)])
            starts.append(s[i])
            cand_branch.append(b)
        offset += phi.size
    order = np.argsort(starts)[::-1][: planner.candidates]
    lo = np.asarray(lows)[order]
    hi = np.asarray(highs)[order]
    cb = np.asarray(cand_branch, dtype=np.int8)[order]

    # 3. refine all candidates at once on [lo, hi]
    phi_best = _refine(planner, point, u, lo, hi, cb, criterion, kw)
    best_grid = int(np.argmax(score))
    phi_all = np.concatenate((phi_best, [phis[best_grid]]))
    b_all = np.concatenate((cb, [branches[best_grid]]))
    _, ind_all, valid_all = evaluate(planner, point, u, phi_all, b_all, **kw)
    final = criterion_score(ind_all, valid_all, criterion)
    k = int(np.argmax(final))
    plan = _answer(
        planner, request, float(phi_all[k]), int(b_all[k]), h2=h2, control_period=control_period
    )
    if return_sweep:  # the valid samples by branch (+1 first), then by φ
        keep = np.flatnonzero(valid)
        keep = keep[np.lexsort((wrap_angle(phis[keep]), -branches[keep]))]
        phi = phis[keep]
        wall = wrap_angle(phi - math.atan2(u[1], u[0]))
        plan = with_sweep(
            plan, wrap_angle(phi), branches[keep], wall, ind, q_grid[keep], valid=keep
        )
    return plan


def _refine(
    planner: ImpactPlanner,
    point: np.ndarray,
    u: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    branch: np.ndarray,
    criterion: str,
    kw: dict[str, Any],
) -> np.ndarray:
    """Maximise the score on each bracket [lo, hi] of φ to ``tolerance``, all brackets at
    once (:func:`.section_search.section_maximise`).

    Returns:
        the refined φ of each bracket [rad], within ``tolerance`` of its maximum.
    """
    branches = np.repeat(branch, SECTION_POINTS)

    def score(x: np.ndarray) -> np.ndarray:
        _, ind, valid = evaluate(planner, point, u, x.ravel(), branches, **kw)
        return criterion_score(ind, valid, criterion).reshape(x.shape)

    return section_maximise(score, lo, hi, planner.tolerance)


def _answer(
    planner: ImpactPlanner,
    request: PlanRequest,
    phi: float,
    branch: int,
    *,
    h2: float = 1.0,
    control_period: float = 1e-3,
) -> ImpactPlan:
    """Recompute the indices at one configuration with the single-configuration functions;
    the linear model's impact (exact, :meth:`.SampledImpactModel.simulate`) and the
    stability limit of the sampled loop there."""
    point, u, criterion = request.point, request.u, request.criterion
    conditions = request.conditions
    wall_stiffness = conditions.wall_stiffness
    approach_speed = conditions.approach_speed
    planar = _chain(planner)
    try:
        q = planar.inverse(point, phi, branch)
    except UnreachableError as exc:  # pragma: no cover - the search only keeps reachable φ
        raise PlanningError(str(exc)) from exc
    H, J, _ = planar.kinematics_batch(q[None, :])
    H, J = H[0], J[0]
    kd = np.asarray(planner.kd)
    try:
        ind = configuration_indices(H, J, u, kd, conditions, max_condition=planner.max_condition)
    except SingularConfigurationError as exc:  # pragma: no cover - excluded by the search
        raise PlanningError(str(exc)) from exc
    prediction = predict_impact(max(ind.a_x, 0.0), ind.c_x, approach_speed)
    linear, stability = linear_outcome(H, J, u, conditions, arm=planner.arm, q=q)
    values = {
        **ind.as_dict(),
        "peak_penetration": linear.peak_penetration if linear else 0.0,
    }
    return ImpactPlan(
        q=q,
        dq=ind.operational.J_H_pinv @ (approach_speed * u),
        branch=branch,
        link_angle=wrap_angle(phi),
        wall_angle=wrap_angle(phi - math.atan2(u[1], u[0])),
        criterion=criterion,
        criterion_value=float(values[CRITERIA[criterion].ranking]),
        **ind.as_dict(),
        prediction=prediction,
        peak_force=prediction.peak_force(wall_stiffness),
        sweep=None,
        linear=linear,
        stability=stability,
    )
