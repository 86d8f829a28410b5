"""The traced mechanism of the impact planner: a self-motion of one dimension (r = n − d = 1).

For r = 1 the self-motion S(p) of a contact point p is a union of curves
(:mod:`.self_motion_curves`). Without a closed form (any arm but the planar 3R of
:mod:`.closed_form_search`) :func:`explore_traced` finds them and searches each whole,
globally, like the closed form does for its two elbow branches (paper Section 4.3,
eqs. 33–37):

1. ``starts`` scrambled-Sobol configurations (and the nominal one) are brought onto S(p)
   (:func:`.chain_search.on_point`);
2. rounds of :data:`SEEDS_PER_ROUND` seeds, mutually apart, among the starts not yet on a
   traced curve, are traced both ways (:func:`.self_motion_curves.trace_curves`); a curve whose
   seed lies on one already traced is dropped, and the starts within :data:`COVER` steps of a
   traced curve are covered. So every curve that a start reaches is traced once, whole;
3. the criterion is evaluated at every sample of every curve (``peak_penetration`` by the
   sampled linear model, :class:`.linear_refinement.SampledModel`, as the closed form does);
4. the best ``candidates`` local maxima along the curves (cyclically on a loop) are refined to
   ``tolerance`` [rad] by a section search along the curve's local parameter s: the point
   θ(s) of S(p) reached from θᵢ + s tᵢ (tᵢ the unit tangent at the sample) by the corrector,
   s between the neighbouring samples (:func:`.section_search.section_maximise`);
5. the best refined point (or sample) is the answer (:func:`.chain_search.finished_plan`).

Functions over the planner's data (:class:`.planner.ImpactPlanner`: ``starts``, ``step``,
``tolerance``, ``candidates``); pure and thread-safe; the plan's ``curves`` counts the curves
traced.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from .chain_search import finished_plan, on_point, score
from .impact_plan import LocalOptimum, NullSpacePlan
from .linear_refinement import SampledModel
from .null_space_search import TIP_TOLERANCE, diverse_best
from .plan_request import CRITERIA, PlanningError, PlanRequest, check_sampled_settings
from .point_memo import PointMemo
from .section_search import SECTION_POINTS, section_maximise
from .self_motion_curves import (
    SelfMotionCurve,
    correct_t,
    distance_to_curves,
    null_direction_t,
    trace_curves,
)

if TYPE_CHECKING:
    from .planner import ImpactPlanner

#: Starts per call brought onto the contact point to find its curves.
DEFAULT_TRACED_STARTS = 128
#: Largest step along a curve [rad] (joint space).
DEFAULT_STEP = 0.05
#: A tighter refinement tolerance on the curve parameter s [rad] than the planner's default
#: (the tests' comparison with the closed form).
DEFAULT_CURVE_TOLERANCE = 1e-7
#: Seeds traced per round, at least this far apart [rad].
SEEDS_PER_ROUND = 8
SEED_SPACING = 0.5
#: A start within COVER × step of a traced curve's sample is on it.
COVER = 1.0
#: Most rounds of seeds.
MAX_ROUNDS = 16


def curves(
    planner: ImpactPlanner,
    point: np.ndarray,
    starts: int | None = None,
    memo: PointMemo | None = None,
) -> tuple[list[SelfMotionCurve], int]:
    """Every curve of the self-motion of ``point`` (d) [m] that a start reaches, each once
    (steps 1–2 of the module), and how many starts reached the point (kept in ``memo``: the
    curves do not depend on the criterion).

    Raises:
        PlanningError: no start reaches the point inside the limits.
    """
    if memo is not None:
        key = ("curves", np.asarray(point, dtype=float).tobytes(), starts)
        return memo.kept(planner, key, lambda: curves(planner, point, starts))
    lower, upper = planner.limits
    uncovered = on_point(planner, point, planner.starts if starts is None else int(starts))
    reached = uncovered.shape[0]
    cover = COVER * planner.step
    kept: list[SelfMotionCurve] = []
    for _ in range(MAX_ROUNDS):
        if uncovered.shape[0] == 0:
            break
        picked = diverse_best(
            uncovered, np.zeros(uncovered.shape[0]), SEEDS_PER_ROUND, SEED_SPACING
        )
        seeds = uncovered[picked]
        traced = trace_curves(planner.chain, seeds, point, lower, upper, planner.step)
        for seed, curve in zip(seeds, traced, strict=True):
            if distance_to_curves(seed[None], kept)[0] > cover:
                kept.append(curve)
        uncovered = uncovered[distance_to_curves(uncovered, kept) > cover]
    return kept, reached


def curve_score(
    planner: ImpactPlanner,
    q: np.ndarray,
    request: PlanRequest,
    *,
    h2: float,
    control_period: float,
) -> np.ndarray:
    """The signed criterion (larger is better, −inf where invalid) of configurations q
    (N×n) [rad] on S(p): :func:`.chain_search.score`, and for ``peak_penetration`` the sampled
    linear model's peak [m] (h2, the control period [s]) where that is valid."""
    u, criterion, conditions = request.u, request.criterion, request.conditions
    f = score(planner, q, u, criterion, conditions)
    if CRITERIA[criterion].sampled and np.any(np.isfinite(f)):
        ok = np.flatnonzero(np.isfinite(f))
        peaks = SampledModel.of(planner, u, conditions, h2, control_period).peaks(q[ok])
        f[ok] = np.where(np.isfinite(peaks), -peaks, -np.inf)
    return f


def explore_traced(
    planner: ImpactPlanner,
    request: PlanRequest,
    return_sweep: bool,
    *,
    starts: int | None = None,
    h2: float = 1.0,
    control_period: float = 1e-3,
    memo: PointMemo | None = None,
) -> NullSpacePlan:
    """Trace, evaluate, refine (see the module) for a request of
    :meth:`.planner.ImpactPlanner.plan`; with ``return_sweep`` the sweep holds every sample of
    the curves and the local optima.

    Args:
        starts: starts of this call (default: the planner's).
        h2, control_period: the null damping scale (eq. 19) and the controller's period
            [s] of the linear model (``peak_penetration``) and the stability limit.
        memo: the caller's :class:`.point_memo.PointMemo` of this contact point: its curves
            are traced once for the plans that share them.

    Raises:
        PlanningError: no start reaches the point inside the limits, every sample is
            singular, or a bad h2 / control_period.
    """
    check_sampled_settings(h2, control_period)
    traced, reached = curves(planner, request.point, starts, memo)
    samples = np.concatenate([c.q for c in traced])
    sampled = {"h2": h2, "control_period": control_period}
    f_samples = curve_score(planner, samples, request, **sampled)
    if not np.any(np.isfinite(f_samples)):
        raise PlanningError(
            "no valid configuration reaches contact_point: every sample of its self-motion "
            "is singular"
        )
    base, lo, hi = _brackets(planner, traced, f_samples)
    refined = _refine(planner, request, base, lo, hi, sampled)
    q = np.vstack((refined, samples[np.argmax(f_samples)]))
    f = curve_score(planner, q, request, **sampled)
    order = np.argsort(-f, kind="stable")
    order = order[np.isfinite(f[order])]
    sign = CRITERIA[request.criterion].sense
    optima = [LocalOptimum(q[i].copy(), float(sign * f[i])) for i in order]
    plan = finished_plan(planner, request, optima, samples, reached, return_sweep, **sampled)
    return replace(plan, curves=len(traced), local_optima=len(optima))


def _brackets(
    planner: ImpactPlanner, traced: list[SelfMotionCurve], f: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The best ``candidates`` local maxima of ``f`` (the samples of ``traced`` in order)
    along their curves: each sample's configuration and tangent (base: θᵢ and tᵢ as K×2×n
    [rad, 1]) and the curve parameter's bracket [lo, hi] to its neighbours."""
    rows: list[tuple[float, np.ndarray, np.ndarray | None, np.ndarray | None]] = []
    offset = 0
    for curve in traced:
        k = curve.q.shape[0]
        s = f[offset : offset + k]
        offset += k
        ring = curve.closed and k >= 3
        left = np.roll(s, 1) if ring else np.concatenate(([-np.inf], s[:-1]))
        right = np.roll(s, -1) if ring else np.concatenate((s[1:], [-np.inf]))
        for i in np.flatnonzero(np.isfinite(s) & (s >= left) & (s >= right)):
            before = curve.q[(i - 1) % k] if ring or i > 0 else None
            after = curve.q[(i + 1) % k] if ring or i < k - 1 else None
            rows.append((float(s[i]), curve.q[i], before, after))
    rows.sort(key=lambda row: -row[0])
    rows = rows[: planner.candidates]
    q = np.array([r[1] for r in rows])
    _, J = planner.chain.tip_and_jacobian_t(q.T)
    t = null_direction_t(J)[0].T
    lo, hi = np.zeros(len(rows)), np.zeros(len(rows))
    for k, (_, qi, before, after) in enumerate(rows):
        ahead = (after if after is not None else qi) - (before if before is not None else qi)
        if float(t[k] @ ahead) < 0.0:
            t[k] = -t[k]
        lo[k] = float(t[k] @ (before - qi)) if before is not None else 0.0
        hi[k] = float(t[k] @ (after - qi)) if after is not None else 0.0
    return np.stack((q, t), axis=1), np.minimum(lo, 0.0), np.maximum(hi, 0.0)


def _on_curve(
    planner: ImpactPlanner, point: np.ndarray, base: np.ndarray, s: np.ndarray
) -> np.ndarray:
    """θ(s) for each bracket k and parameter s[k, j] (K×P [rad]): the corrector from
    θₖ + s tₖ; rows off the point are NaN (K·P×n)."""
    predicted = base[:, None, 0] + s[:, :, None] * base[:, None, 1]
    q_t, err, _ = correct_t(planner.chain, predicted.reshape(-1, base.shape[2]).T, point)
    q = q_t.T.copy()
    q[err > TIP_TOLERANCE] = np.nan
    return q


def _refine(
    planner: ImpactPlanner,
    request: PlanRequest,
    base: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    sampled: dict[str, float],
) -> np.ndarray:
    """The best point (K×n) [rad] of each bracket along its curve (step 4 of the module)."""
    point = request.point

    def value(s: np.ndarray) -> np.ndarray:
        q = _on_curve(planner, point, base, s)
        f = np.full(q.shape[0], -np.inf)
        ok = np.flatnonzero(np.all(np.isfinite(q), axis=1))
        if ok.size:
            f[ok] = curve_score(planner, q[ok], request, **sampled)
        return f.reshape(s.shape)

    best = section_maximise(value, lo, hi, planner.tolerance, SECTION_POINTS)
    q = _on_curve(planner, point, base, best[:, None])
    return q[np.all(np.isfinite(q), axis=1)]
