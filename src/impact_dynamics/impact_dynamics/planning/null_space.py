"""The searched mechanism of the impact planner: the self-motion of r = n − d ≥ 2 dimensions.

For a contact point p the self-motion set S(p) = {θ : tip(θ) = p, θ within the joint limits}
has n − m dimensions (4 for the Panda, 2 for the planar 4R). On it the planner maximises one
criterion of :data:`.plan_request.CRITERIA` (paper Section 4.3, eqs. 33–37; smaller-is-better
ones negated). The landscape has many local optima, some in narrow basins (joints on their
limits, ridges near singular configurations), so the search spends little on each of many
starts and much on few:

1. ``starts`` scrambled-Sobol configurations (and the nominal one) are brought onto S(p) by
   damped least-squares inverse kinematics (:func:`.null_space_search.project`);
2. screening: each takes :data:`SCREEN_ITERATIONS` quasi-Newton steps, the ``refine`` best
   ``iterations`` more (:class:`.ascent.QuasiNewton`, analytic gradients of
   :mod:`.task_gradient`);
3. the ``polish`` best, with their spherical-shoulder twins (:meth:`.NullSpaceSearch.flipped`)
   and a grid over any joint that does not move the tip (the Panda's joint 7), take
   4 × ``iterations`` Newton steps on the tangent space (:class:`.ascent.Newton`). Steps 2–3
   climb the criterion's ``screened_on`` when it names one (peak_penetration: a_x), and
   then the polished rows take 4 × ``iterations`` Newton steps of the requested criterion;
4. those of the :data:`CONTINUED` best distinct rows not converged yet take 4 × ``iterations``
   more (:meth:`.NullSpaceSearch.polished`): on a narrow ridge near a singular configuration
   the steps, limited to ``MAX_STEP`` and halved when refused, climb slowly along it;
5. the end points, merged when closer than :data:`DISTINCT_OPTIMUM` rad, are the local optima;
   the best is the answer, its indices recomputed by :func:`.task_indices.impact_indices` on
   Pinocchio's H and J (:func:`.chain_search.finished_plan`, what it shares with the traced
   self-motion of :mod:`.traced_self_motion`).

Numerics: :mod:`.null_space_search`, :mod:`.ascent`, :mod:`.criterion_batch` (batched H, J:
:class:`.serial_chain.SerialChain`; indices: :class:`.task_batch.TaskBatch`); the request and
``plan``: :mod:`.planner`. Functions over the planner's data (:class:`.planner.ImpactPlanner`:
``starts``, ``refine``, ``polish``, ``iterations``, ``seed``); deterministic (fixed seed), pure
and thread-safe (no Pinocchio ``data`` or cache is shared).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..measures.indices import ImpactConditions
from .chain_search import finished_plan, on_point, score
from .criterion_batch import signed_criterion_and_gradient
from .impact_plan import LocalOptimum, NullSpacePlan
from .linear_refinement import SampledModel
from .null_space_search import DISTINCT_OPTIMUM, NullSpaceSearch, diverse_best
from .plan_request import CRITERIA, PlanningError, PlanRequest, check_sampled_settings
from .point_memo import PointMemo

if TYPE_CHECKING:
    from .planner import ImpactPlanner

#: Random starts per call (plus the nominal configuration), brought onto the self-motion.
DEFAULT_STARTS = 512
#: Best distinct starts kept after the screening.
DEFAULT_REFINE = 96
#: Best distinct screened rows (and their flipped twins) refined by Newton steps.
DEFAULT_POLISH = 16
#: Quasi-Newton steps of the ``refine`` best; Newton steps are four times as many.
DEFAULT_ITERATIONS = 2
#: Quasi-Newton steps of every start on the point.
SCREEN_ITERATIONS = 2
#: Best distinct Newton-polished rows whose ascent continues (step 4 of the module).
CONTINUED = 2
#: The criterion that steps 2–3 climb for a requested one (default: itself). The 1-D peak
#: (eq. 35) falls as a_x rises; near singular configurations its optima sit on narrow ridges
#: (on the Panda a Newton ascent from 0.2 rad away in the null space reaches one from half the
#: starts) inside a_x's wider basins (half from 0.5 rad), so the starts climb a_x first.


def value_and_gradient(
    planner: ImpactPlanner,
    q: np.ndarray,
    u: np.ndarray,
    criterion: str,
    conditions: ImpactConditions,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`.chain_search.score` of q (K×n) [rad] without the limit test, its analytic
    gradient (K×n) [criterion unit/rad], J (K×m×n) [m/rad] and the tip (K×m) [m]
    (:func:`.criterion_batch.signed_criterion_and_gradient`)."""
    kd = np.asarray(planner.kd)
    return signed_criterion_and_gradient(
        planner.chain, q, u, kd, criterion, conditions, planner.max_condition
    )


def stages(planner: ImpactPlanner, seeds: int) -> list[tuple[int, int, str]]:
    """The screening's stages (rows kept, steps, method) from ``seeds`` starts on the point
    (step 2 of the module)."""
    return [
        (seeds, SCREEN_ITERATIONS, "quasi-newton"),
        (planner.refine, planner.iterations, "quasi-newton"),
    ]


def search_space(
    planner: ImpactPlanner,
    point: np.ndarray,
    u: np.ndarray,
    criterion: str,
    conditions: ImpactConditions,
) -> NullSpaceSearch:
    """The local search on the self-motion of ``point`` [m] for ``criterion`` along u."""
    return NullSpaceSearch(
        planner.chain,
        point,
        *planner.limits,
        score=lambda x: score(planner, x, u, criterion, conditions),
        gradient=lambda x: value_and_gradient(planner, x, u, criterion, conditions),
    )


def explore_searched(
    planner: ImpactPlanner,
    request: PlanRequest,
    return_sweep: bool,
    *,
    starts: int | None = None,
    h2: float = 1.0,
    control_period: float = 1e-3,
    memo: PointMemo | None = None,
) -> NullSpacePlan:
    """The many-start search (see the module) for a request of
    :meth:`.planner.ImpactPlanner.plan`; with ``return_sweep`` the sweep holds the starts
    brought onto the self-motion and the local optima, by a_x.

    Args:
        starts: random starts of this call (default: the planner's).
        h2, control_period: the null damping scale (eq. 19) and the controller's period
            [s] of the answer's linear model and stability limit.
        memo: the caller's :class:`.point_memo.PointMemo` of this contact point: the starts
            on it, steps 2–3's screening and the first Newton steps of its polish are
            computed once for the plans that share them (a_x and peak_penetration, which
            climbs a_x first).

    Raises:
        PlanningError: no start reaches the point inside the limits, or all are singular,
            or a bad h2 / control_period.
    """
    check_sampled_settings(h2, control_period)
    point, u, criterion = request.point, request.u, request.criterion
    conditions = request.conditions
    count = planner.starts if starts is None else int(starts)
    # the starts on the point, the screened rows and their first Newton steps on the screening
    # criterion, through the caller's memo (one of this plan's own without): what a_x and
    # peak_penetration share
    memo = PointMemo() if memo is None else memo
    samples = on_point(planner, point, count, memo)
    screened_on = CRITERIA[criterion].screened_on or criterion
    screening = search_space(planner, point, u, screened_on, conditions)
    steps = 4 * planner.iterations
    key = (screened_on, point.tobytes(), u.tobytes(), conditions, count)
    q, f = memo.kept(planner, ("screened", *key), lambda: _screened(planner, screening, samples))
    start = memo.kept(planner, ("newton", *key), lambda: screening.newton(q, steps))
    search = screening
    if screened_on != criterion:
        search = search_space(planner, point, u, criterion, conditions)
        q, f = screening.polished(q, steps, start=start)
        start = None
    q, f = search.polished(q, steps, CONTINUED, start=start)
    distinct = diverse_best(q, f, f.size, DISTINCT_OPTIMUM)
    optima = [LocalOptimum(q[i].copy(), float(CRITERIA[criterion].sense * f[i])) for i in distinct]
    sampled = {"h2": h2, "control_period": control_period}
    if CRITERIA[criterion].sampled:  # ranked by eq. 35: the sampled model's least near it
        # eq. 35 knows no gate and no limits: the optima ranked again by the sampled model
        # of the controller as it runs, the best of them refined
        model = SampledModel.of(planner, u, conditions, h2, control_period)
        peaks = model.peaks(np.array([o.q for o in optima]))
        order = np.argsort(np.where(np.isfinite(peaks), peaks, np.inf), kind="stable")
        optima = [optima[i] for i in order]
        q_best, peak = model.refine(optima[0].q, point, planner.limits)
        optima[0] = LocalOptimum(q_best, peak)
    return finished_plan(
        planner, request, optima, samples, samples.shape[0], return_sweep, **sampled
    )


def _screened(
    planner: ImpactPlanner, screening: NullSpaceSearch, samples: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Steps 2–3 of the module up to the polish: the ``polish`` best distinct screened rows
    (their flipped twins and the free joint's grid among them) (K×n) [rad] and their scores.

    Raises:
        PlanningError: every start is singular.
    """
    q, f = screening.ascend(samples, stages(planner, samples.shape[0]))
    if q.shape[0] == 0:
        raise PlanningError(
            "no valid configuration reaches contact_point: every one found is singular"
        )
    q = q[: planner.polish]
    q = np.concatenate((q, screening.flipped(q)))
    q, f = screening.free_joint_grid(q, screening.score(q))
    best = diverse_best(q, f, planner.polish)
    return q[best], f[best]
