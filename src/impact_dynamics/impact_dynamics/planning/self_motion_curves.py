"""The self-motion of a contact point traced as curves, for an arm with r = n − m = 1.

For n = m + 1 joints the self-motion S(p) = {θ : tip(θ) = p, θ within the joint limits} of a
contact point p (paper Section 4.3) is, away from the rare points p where J loses rank on it,
a union of smooth 1-D curves: closed loops, and arcs that end on the joint limits. Here they are
traced by predictor–corrector continuation, every curve of a batch at once (the batch last):

- :func:`null_direction_t`: the oriented unit tangent t of S(p), the null vector of J
  (m×(m+1)) by cofactors, tᵢ ∝ (−1)^{m+i} det(J without column i), so that
  det([J; tᵀ]) = |t|² > 0: the orientation is continuous along a curve;
- :func:`correct_t`: Gauss–Newton steps back onto p, Jᵀ (J Jᵀ + λ² I)⁻¹ e
  (:func:`.null_space_search.dls_step_t`), perpendicular to the curve;
- :func:`trace_curves`: from each seed on S(p), two tracks (along ±t) take steps of
  ``step`` [rad] (predictor θ + h t, then the corrector; the step halves where the corrector
  fails or the tangent turns too fast); a track ends where it meets its twin (a closed loop),
  where it crosses a joint limit (the crossing solved exactly: tip(θ) = p with that joint on
  its limit, :func:`_limit_crossing`), or where its step falls below :data:`MIN_STEP` (a
  singular point of the curve).

Pure numpy on :class:`.serial_chain.SerialChain`; angles [rad], lengths [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.serial_chain import SerialChain
from .null_space_search import TIP_TOLERANCE, dls_step_t

#: Gauss–Newton steps of one correction, at most; a point is on p within CORRECTED [m].
CORRECTOR_ITERATIONS = 6
CORRECTED = 1e-11
#: Least cosine between the tangents at the ends of an accepted step.
MIN_TURN_COSINE = 0.95
#: Shortest step [rad] before a track gives up (a singular point of its curve).
MIN_STEP = 1e-5
#: Most steps of a track.
MAX_STEPS = 4000


@dataclass(frozen=True)
class SelfMotionCurve:
    """One traced curve of S(p).

    Attributes:
        q: its samples in order along it (K×n) [rad], at most one step apart.
        closed: a closed loop (the last sample is followed by the first), else an arc whose
            ends are on joint limits (or at a singular point of the curve).
    """

    q: np.ndarray
    closed: bool


def null_direction_t(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The unit null vector of each J (m×(m+1)×N) [m/rad], oriented by det([J; tᵀ]) > 0
    (n×N), and the norm of the cofactor vector (N) [m^m/rad^m], 0 where J loses rank."""
    m, n, _ = J.shape
    stacked = np.moveaxis(J, -1, 0)  # N×m×n
    t = np.empty((n, stacked.shape[0]))
    for i in range(n):
        columns = [c for c in range(n) if c != i]
        t[i] = (-1.0) ** (m + i) * np.linalg.det(stacked[:, :, columns])
    norm = np.sqrt(np.einsum("in,in->n", t, t))
    return t / np.maximum(norm, 1e-300), norm


def correct_t(
    chain: SerialChain, q_t: np.ndarray, point: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss–Newton steps of each configuration of q_t (n×N) [rad] onto ``point`` (m) [m],
    without joint limits.

    Returns:
        the configurations (n×N), their tip errors (N) [m] and J there (m×n×N) [m/rad].
    """
    q_t = np.array(q_t, dtype=float)
    target = np.asarray(point, dtype=float)[:, None]
    for k in range(CORRECTOR_ITERATIONS + 1):
        tip, J = chain.tip_and_jacobian_t(q_t)
        e = target - tip
        err = np.sqrt(np.einsum("an,an->n", e, e))
        moving = err > CORRECTED
        if k == CORRECTOR_ITERATIONS or not np.any(moving):
            return q_t, err, J
        q_t[:, moving] += dls_step_t(J[:, :, moving], e[:, moving])
    raise AssertionError("unreachable")  # pragma: no cover


def _limit_crossing(
    chain: SerialChain,
    inside: np.ndarray,
    outside: np.ndarray,
    point: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> np.ndarray | None:
    """The point of S(p) where the curve from ``inside`` to ``outside`` (n, one step apart)
    crosses the first joint limit on the chord: tip(θ) = p and θⱼ on its limit, by Newton
    steps on the square system [J; eⱼᵀ]; None when it does not converge inside the other
    limits."""
    chord = outside - inside
    with np.errstate(divide="ignore", invalid="ignore"):
        bound_crossed = np.where(outside > upper, upper, np.where(outside < lower, lower, np.nan))
        fraction = np.where(np.isfinite(bound_crossed), (bound_crossed - inside) / chord, np.inf)
    j = int(np.argmin(fraction))
    bound = upper[j] if outside[j] > upper[j] else lower[j]
    q = inside + fraction[j] * chord
    row = np.eye(q.size)[j]
    target = np.asarray(point, dtype=float)
    for _ in range(2 * CORRECTOR_ITERATIONS):
        tip, J = chain.tip_and_jacobian_t(q[:, None])
        e = np.concatenate((target - tip[:, 0], [bound - q[j]]))
        if float(np.linalg.norm(e)) <= CORRECTED:
            break
        q = q + dls_step_t(np.concatenate((J, row[None, :, None])), e[:, None])[:, 0]
    else:
        return None
    q[j] = bound
    if np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12):
        return np.clip(q, lower, upper)
    return None


def trace_curves(
    chain: SerialChain,
    seeds: np.ndarray,
    point: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    step: float,
) -> list[SelfMotionCurve]:
    """The curve of S(p) through each seed (rows of ``seeds``, K×n [rad], on p inside the
    limits), traced both ways at once (see the module) with steps of at most ``step`` [rad].

    Returns:
        one curve per seed, in the seeds' order (two seeds on one curve give it twice).
    """
    seeds = np.asarray(seeds, dtype=float)
    count, n = seeds.shape
    _, J0 = chain.tip_and_jacobian_t(seeds.T)
    t0, _ = null_direction_t(J0)
    q = np.repeat(seeds.T, 2, axis=1)  # tracks 2i (+t) and 2i+1 (−t) of seed i
    t = np.repeat(t0, 2, axis=1) * np.tile([1.0, -1.0], count)
    h = np.full(2 * count, float(step))
    steps = np.zeros(2 * count, dtype=int)
    active = np.ones(2 * count, dtype=bool)
    closed = np.zeros(count, dtype=bool)
    twin = np.arange(2 * count) ^ 1
    paths: list[list[np.ndarray]] = [[] for _ in range(2 * count)]
    for _ in range(MAX_STEPS):
        cols = np.flatnonzero(active)
        if cols.size == 0:
            break
        trial, err, J = correct_t(chain, q[:, cols] + h[cols] * t[:, cols], point)
        t_new, norm = null_direction_t(J)
        turn = np.einsum("in,in->n", t_new, t[:, cols])
        t_new *= np.where(turn < 0.0, -1.0, 1.0)
        moved = np.sqrt(np.einsum("in,in->n", trial - q[:, cols], trial - q[:, cols]))
        good = (err <= TIP_TOLERANCE) & (np.abs(turn) >= MIN_TURN_COSINE) & (norm > 0.0)
        good &= moved <= 1.5 * h[cols]
        for k in np.flatnonzero(~good):
            track = cols[k]
            h[track] *= 0.5
            active[track] = h[track] >= MIN_STEP
        for k in np.flatnonzero(good):
            track = cols[k]
            x = trial[:, k]
            if np.any(x < lower) or np.any(x > upper):
                end = _limit_crossing(chain, q[:, track], x, point, lower, upper)
                if end is not None:
                    paths[track].append(end)
                active[track] = False
                continue
            paths[track].append(x)
            q[:, track], t[:, track] = x, t_new[:, k]
            steps[track] += 1
            h[track] = min(float(step), 1.5 * h[track])
        # a track that reaches its twin's end closes a loop
        for track in np.flatnonzero(active):
            other = twin[track]
            if steps[track] >= 2 and steps[track] + steps[other] >= 4:
                gap = q[:, track] - q[:, other]
                if float(np.sqrt(gap @ gap)) <= 1.5 * step:
                    active[track] = active[other] = False
                    closed[track // 2] = True
    curves = []
    for i in range(count):
        backward = paths[2 * i + 1][::-1]
        rows = [*backward, seeds[i], *paths[2 * i]]
        curves.append(SelfMotionCurve(np.array(rows).reshape(-1, n), bool(closed[i])))
    return curves


def distance_to_curves(q: np.ndarray, curves: list[SelfMotionCurve]) -> np.ndarray:
    """The distance (N) [rad] from each row of q (N×n) to the nearest sample of ``curves``
    (inf without curves)."""
    if not curves:
        return np.full(q.shape[0], np.inf)
    samples = np.concatenate([c.q for c in curves])
    square = (
        np.einsum("kn,kn->k", q, q)[:, None]
        + np.einsum("sn,sn->s", samples, samples)[None, :]
        - 2.0 * q @ samples.T
    )
    return np.sqrt(np.maximum(square.min(axis=1), 0.0))
