"""What the traced and the searched self-motion share: the chain, its starts and the answer.

Both mechanisms of :class:`.planner.ImpactPlanner` without a closed form — searched (r ≥ 2,
:mod:`.null_space`) and traced (r = 1, :mod:`.traced_self_motion`) — work on the batched
kinematics of :class:`.serial_chain.SerialChain` inside the search's joint limits (the URDF's
less a margin, :func:`.contact_configuration.search_limits`), start from scrambled-Sobol
configurations brought onto the contact point by damped least-squares inverse kinematics
(:func:`on_point`), judge configurations by a criterion of :data:`.plan_request.CRITERIA`
(eqs. 33–37, :func:`score`) and answer with a :class:`.impact_plan.NullSpacePlan` whose indices
are recomputed on Pinocchio's H and J (:func:`.task_indices.impact_indices`), with the sampled
linear model's impact and the stability limit of the sampled loop there
(:func:`finished_plan`). Functions over the planner's data; pure and thread-safe: no Pinocchio
``data`` or cache is shared.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..law.operational import SingularConfigurationError
from ..measures.indices import PAPER_CONDITIONS, ImpactConditions, IndicesBatch, indices_batch
from ..measures.task_indices import ImpactIndices, impact_indices
from ..model.arm import symmetric_from_upper
from .criteria import CRITERIA
from .criterion_batch import signed_criterion
from .impact_plan import LocalOptimum, NullSpacePlan, linear_outcome, with_sweep
from .null_space_search import IK_ITERATIONS, TIP_TOLERANCE
from .null_space_search import project as project_chain
from .plan_request import PlanningError, PlanRequest
from .point_memo import PointMemo

if TYPE_CHECKING:
    from .planner import ImpactPlanner


def evaluate(
    planner: ImpactPlanner,
    q: np.ndarray,
    u: np.ndarray,
    conditions: ImpactConditions = PAPER_CONDITIONS,
) -> tuple[IndicesBatch, np.ndarray]:
    """Indices of configurations q (N×n) [rad] along u and their validity.

    Valid: inside the joint limits, cond(J H⁻¹ Jᵀ) ≤ ``max_condition``, finite indices.
    (Whether the tip is on the contact point is the caller's business.)
    """
    H, _, J = planner.chain.dynamics(q)
    ind = indices_batch(H, J, u, np.asarray(planner.kd), conditions, closed_form=False)
    valid = planner.admissible(q, ind.condition)
    return ind, valid & ind.finite()


def score(
    planner: ImpactPlanner,
    q: np.ndarray,
    u: np.ndarray,
    criterion: str,
    conditions: ImpactConditions,
) -> np.ndarray:
    """The criterion of each configuration q (N×n) [rad], signed so that larger is better;
    −inf where invalid (outside the limits, cond(J H⁻¹ Jᵀ) > ``max_condition``, or not
    finite): :func:`evaluate`'s values, computed for the criterion alone
    (:func:`.criterion_batch.signed_criterion`)."""
    kd = np.asarray(planner.kd)
    return signed_criterion(
        planner.chain, q, u, kd, criterion, conditions, planner.max_condition, planner.limits
    )


def project(
    planner: ImpactPlanner, q: np.ndarray, point: np.ndarray, iterations: int = IK_ITERATIONS
) -> tuple[np.ndarray, np.ndarray]:
    """Damped least-squares inverse kinematics of every row of q (N×n) onto ``point``
    inside the search's limits (:func:`.null_space_search.project`).

    Returns:
        the configurations (N×n) [rad] and their tip errors |tip − p| (N) [m].
    """
    return project_chain(planner.chain, q, point, *planner.limits, iterations)


def start_configurations(planner: ImpactPlanner, count: int) -> np.ndarray:
    """``count`` scrambled-Sobol configurations inside the limits [rad] (the first of the
    next power of two, as scipy wants), after the nominal configuration when given."""
    lower, upper = planner.limits
    from scipy.stats import qmc

    sobol = qmc.Sobol(lower.size, scramble=True, seed=planner.seed)
    unit = sobol.random_base2(max(0, math.ceil(math.log2(max(count, 1)))))[:count]
    q = lower + unit * (upper - lower)
    if planner.nominal is not None:
        q = np.vstack((np.asarray(planner.nominal), q))
    return q


def on_point(
    planner: ImpactPlanner, point: np.ndarray, count: int, memo: PointMemo | None = None
) -> np.ndarray:
    """``count`` starts (:func:`start_configurations`) brought onto the contact point by
    :func:`project`: those that reach it (K×n) [rad], the samples of its self-motion (kept in
    ``memo`` for the next plan at the point).

    Raises:
        PlanningError: none reaches the point inside the limits.
    """
    if memo is not None:
        key = ("on_point", np.asarray(point, dtype=float).tobytes(), int(count))
        return memo.kept(planner, key, lambda: on_point(planner, point, count))
    q, err = project(planner, start_configurations(planner, count), point)
    reached = err <= TIP_TOLERANCE
    if not np.any(reached):
        raise PlanningError(
            f"contact_point unreachable: no configuration inside the joint limits puts the "
            f"tip on {point.tolist()} m (closest {float(np.min(err)):.4g} m off)"
        )
    return q[reached]


def finished_plan(
    planner: ImpactPlanner,
    request: PlanRequest,
    optima: list[LocalOptimum],
    samples: np.ndarray,
    starts: int,
    return_sweep: bool,
    *,
    h2: float,
    control_period: float,
) -> NullSpacePlan:
    """The answer at the best of ``optima`` (best first; for ``peak_penetration`` the first
    one's value is the linear model's peak [m]): its indices recomputed on Pinocchio's H and
    J, the linear model's impact and the sampled loop's stability limit there (h2, the
    control period [s]), and with ``return_sweep`` the sweep of ``samples`` (K×n [rad], on
    the self-motion) and the optima; ``starts``: the starts that reached the point."""
    point, u, criterion = request.point, request.u, request.criterion
    conditions = request.conditions
    plan = _answer(planner, optima[0].q, point, u, criterion, conditions, optima, starts)
    linear, stability = linear_outcome(
        *_matrices(planner, plan.q), u, conditions, arm=planner.arm, q=plan.q
    )
    value = linear.peak_penetration if linear and CRITERIA[criterion].sampled else None
    plan = replace(plan, linear=linear, stability=stability)
    plan = replace(plan, criterion_value=value) if value is not None else plan
    if return_sweep:
        plan = _with_sweep(planner, plan, samples, optima, u, conditions)
    return plan


def _matrices(planner: ImpactPlanner, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """H [kg m²] and the task rows of J [m/rad] at q from Pinocchio."""
    model = planner.arm.model
    data = model.createData()
    H = symmetric_from_upper(pin.crba(model, data, q))
    J6 = pin.computeFrameJacobian(model, data, q, planner.arm.tip_frame_id, pin.LOCAL_WORLD_ALIGNED)
    return H, J6[list(planner.chain.task_axes)].copy()


def _indices(
    planner: ImpactPlanner, q: np.ndarray, u: np.ndarray, conditions: ImpactConditions
) -> tuple[ImpactIndices, np.ndarray, np.ndarray]:
    """Indices at q from Pinocchio's H⁻¹ and J; also the tip position and rotation."""
    model, frame = planner.arm.model, planner.arm.tip_frame_id
    data = model.createData()
    H_inv = symmetric_from_upper(pin.computeMinverse(model, data, q))
    J6 = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
    placement = data.oMf[frame]
    rows = list(planner.chain.task_axes)
    try:
        kd = np.asarray(planner.kd)
        ind = impact_indices(
            J6[rows], H_inv, u, kd, conditions, max_condition=planner.max_condition
        )
    except SingularConfigurationError as exc:  # pragma: no cover - excluded by the search
        raise PlanningError(str(exc)) from exc
    return ind, np.array(placement.translation)[rows], np.array(placement.rotation)


def _angles(
    planner: ImpactPlanner, q: np.ndarray, u: np.ndarray, rotation: np.ndarray
) -> tuple[float, float]:
    """The answer's (link angle, wall angle) [rad]: for a task of d = 2 the last link's
    absolute angle Σθᵢ and its angle from u; for d = 3 (no link angle: 0) the angle between
    the tip frame's z axis and u."""
    if planner.dims == 2:
        link = math.remainder(float(np.sum(q)), 2.0 * math.pi)
        return link, math.remainder(link - math.atan2(u[1], u[0]), 2.0 * math.pi)
    axis = rotation[:, 2]
    return 0.0, math.acos(max(-1.0, min(1.0, float(axis @ u))))


def _answer(
    planner: ImpactPlanner,
    q: np.ndarray,
    point: np.ndarray,
    u: np.ndarray,
    criterion: str,
    conditions: ImpactConditions,
    optima: list[LocalOptimum],
    starts: int,
) -> NullSpacePlan:
    ind, tip, rotation = _indices(planner, q, u, conditions)
    link_angle, wall_angle = _angles(planner, q, u, rotation)
    return NullSpacePlan(
        q=q.copy(),
        dq=ind.J_H_pinv @ (conditions.approach_speed * u),
        branch=0,
        link_angle=link_angle,
        wall_angle=wall_angle,
        criterion=criterion,
        criterion_value=ind.value(CRITERIA[criterion].ranking),
        **ind.as_dict(),
        prediction=ind.prediction,
        peak_force=ind.peak_force,
        sweep=None,
        local_optima=len(optima),
        optima=tuple(optima),
        starts=starts,
        tip_error=float(np.linalg.norm(tip - point)),
    )


def _with_sweep(
    planner: ImpactPlanner,
    plan: NullSpacePlan,
    samples: np.ndarray,
    optima: list[LocalOptimum],
    u: np.ndarray,
    conditions: ImpactConditions,
) -> NullSpacePlan:
    """``plan`` with the sweep: the valid samples of the self-motion (the starts brought
    onto it, N×n [rad]) and the local optima, by a_x (branch 0)."""
    q = np.vstack((samples, [o.q for o in optima]))
    ind, valid = evaluate(planner, q, u, conditions)
    keep = np.flatnonzero(valid)
    keep = keep[np.argsort(ind.a_x[keep], kind="stable")]
    q = q[keep]
    rotations, _ = planner.chain.tip_pose(q)
    angles = np.array([_angles(planner, qi, u, Ri) for qi, Ri in zip(q, rotations, strict=True)])
    branch = np.zeros(q.shape[0], dtype=np.int8)
    return with_sweep(plan, angles[:, 0], branch, angles[:, 1], ind, q, valid=keep)
