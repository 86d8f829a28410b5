"""A batched section search: the maximum of many scalar functions on their brackets at once.

Both mechanisms of a self-motion of one dimension refine the best samples of their sweep with
it: the closed-form one along the last link's angle φ [rad] (:mod:`.closed_form_search`), the
traced one along the curve's local parameter s [rad] (:mod:`.traced_self_motion`). Each stage
samples every bracket uniformly (:data:`SECTION_POINTS` points, one batch evaluation for all
brackets) and keeps ± one spacing around its best sample, shrinking the bracket by
(SECTION_POINTS − 1)/2 per stage (golden section: 1.618 per evaluation, so ~20 sequential
evaluations instead of 4 for a tolerance of 1e-6 of a bracket of 0.02). Like golden section it
converges to the maximum of a bracket on which the function is unimodal.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Samples per bracket and stage (odd, so the centre is a sample).
SECTION_POINTS = 33


def section_maximise(
    score: Callable[[np.ndarray], np.ndarray],
    lo: np.ndarray,
    hi: np.ndarray,
    tolerance: float,
    points: int = SECTION_POINTS,
) -> np.ndarray:
    """The argument of the maximum of each bracket [lo, hi] (K each), to ``tolerance``.

    Args:
        score: values (K×P, larger is better, −inf where invalid) of arguments x (K×P), row k
            inside bracket k.
        lo, hi: the brackets' ends; tolerance: the half-width at which the search stops (> 0).
        points: samples per bracket and stage (odd, ≥ 3).

    Returns:
        the best argument of each bracket (K), within ``tolerance`` of its maximum.
    """
    offsets = np.linspace(-1.0, 1.0, points)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    rows = np.arange(lo.size)
    while True:
        x = np.clip(centre[:, None] + half[:, None] * offsets[None, :], lo[:, None], hi[:, None])
        centre = x[rows, np.argmax(score(x), axis=1)]
        half = half * (2.0 / (points - 1))
        if float(np.max(half)) <= tolerance:
            return centre
