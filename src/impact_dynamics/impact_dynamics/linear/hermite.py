"""Cubic Hermite interpolation between two samples of a value and its rate.

Between times t₀ and t₁ = t₀ + h with samples x₀, ẋ₀ and x₁, ẋ₁, the cubic

    p(s) = x₀ + h ẋ₀ s + b s² + a s³,   s = (t − t₀)/h ∈ [0, 1],
    b = 3 (x₁ − x₀) − h (2 ẋ₀ + ẋ₁),   a = 2 (x₀ − x₁) + h (ẋ₀ + ẋ₁),

matches both values and both rates. Its error is h⁴ max|x⁗| / 384, so for a smooth motion
sampled every h it locates a peak or a zero crossing far better than the samples themselves:
an oscillation of ω [rad/s] sampled at ωh = 0.1 is interpolated to about 3e-7 of its amplitude.

Used by the simulator for the exact peak inside a step (from its RK4 substeps), by the job's
metrics for contact onset and separation, and by the linear impact model (:mod:`.sampled_impact`)
for its batch peaks. Plain floats for the scalar versions (the simulator calls them at 1 kHz),
numpy arrays for the batch version.
"""

from __future__ import annotations

import math

import numpy as np


def _coefficients(
    x0: float, v0: float, x1: float, v1: float, h: float
) -> tuple[float, float, float]:
    """(a, b, c) of p(s) = x₀ + c s + b s² + a s³."""
    c = h * v0
    b = 3.0 * (x1 - x0) - h * (2.0 * v0 + v1)
    a = 2.0 * (x0 - x1) + h * (v0 + v1)
    return a, b, c


def hermite_value(x0: float, v0: float, x1: float, v1: float, h: float, s: float) -> float:
    """p(s) for s ∈ [0, 1] (values [any unit], rates [unit/s], h [s])."""
    a, b, c = _coefficients(x0, v0, x1, v1, h)
    return x0 + s * (c + s * (b + s * a))


def hermite_rate(x0: float, v0: float, x1: float, v1: float, h: float, s: float) -> float:
    """dp/dt at s [unit/s]."""
    a, b, c = _coefficients(x0, v0, x1, v1, h)
    return (c + s * (2.0 * b + 3.0 * a * s)) / h


def hermite_peak(x0: float, v0: float, x1: float, v1: float, h: float) -> tuple[float, float]:
    """The maximum of the cubic on a bracket where the rate turns from ẋ₀ > 0 to ẋ₁ ≤ 0.

    Returns:
        (s, p(s)): the fraction of h at which the cubic's rate is zero, and its value there.
        When the rates do not bracket a maximum (ẋ₀ ≤ 0 or ẋ₁ > 0) the larger end sample is
        returned (s = 0 or 1).
    """
    if not (v0 > 0.0 and v1 <= 0.0):
        return (0.0, x0) if x0 >= x1 else (1.0, x1)
    a, b, c = _coefficients(x0, v0, x1, v1, h)
    # p'(s) = 3a s² + 2b s + c with p'(0) = h ẋ₀ > 0 and p'(1) = h ẋ₁ ≤ 0: exactly one root
    # in (0, 1]; the stable quadratic formula avoids cancellation for small a.
    disc = max(b * b - 3.0 * a * c, 0.0)
    q = -(b + math.copysign(math.sqrt(disc), b))
    candidates = []
    if q != 0.0:
        candidates.append(c / q)
        if a != 0.0:
            candidates.append(q / (3.0 * a))
    s = next((r for r in candidates if 0.0 <= r <= 1.0), v0 / (v0 - v1))
    return s, x0 + s * (c + s * (b + s * a))


def hermite_root(x0: float, v0: float, x1: float, v1: float, h: float) -> float:
    """The fraction s ∈ [0, 1] at which the cubic crosses zero, for x₀ and x₁ of opposite sign
    (or one of them zero): Newton's method from the linear interpolant, kept in the bracket.
    """
    if x0 == x1:
        return 1.0
    lo, hi = 0.0, 1.0
    sign0 = x0 > 0.0
    s = x0 / (x0 - x1)
    a, b, c = _coefficients(x0, v0, x1, v1, h)
    for _ in range(30):
        p = x0 + s * (c + s * (b + s * a))
        if (p > 0.0) == sign0:
            lo = s
        else:
            hi = s
        dp = c + s * (2.0 * b + 3.0 * a * s)
        step = p / dp if dp != 0.0 else math.inf
        s_new = s - step
        if not lo <= s_new <= hi:  # Newton left the bracket: bisect instead
            s_new = 0.5 * (lo + hi)
        if abs(s_new - s) <= 1e-15:
            return s_new
        s = s_new
    return s


def hermite_peak_batch(
    x0: np.ndarray, v0: np.ndarray, x1: np.ndarray, v1: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`hermite_peak` elementwise, for brackets where ẋ₀ > 0 ≥ ẋ₁ (others: larger end)."""
    x0, v0, x1, v1 = (np.asarray(v, dtype=float) for v in (x0, v0, x1, v1))
    c = h * v0
    b = 3.0 * (x1 - x0) - h * (2.0 * v0 + v1)
    a = 2.0 * (x0 - x1) + h * (v0 + v1)
    with np.errstate(all="ignore"):
        q = -(b + np.copysign(np.sqrt(np.maximum(b * b - 3.0 * a * c, 0.0)), b))
        r1 = c / q
        r2 = q / (3.0 * a)
        linear = v0 / (v0 - v1)
    inside1 = np.isfinite(r1) & (r1 >= 0.0) & (r1 <= 1.0)
    inside2 = np.isfinite(r2) & (r2 >= 0.0) & (r2 <= 1.0)
    s = np.where(inside1, r1, np.where(inside2, r2, linear))
    peak = x0 + s * (c + s * (b + s * a))
    bracket = (v0 > 0.0) & (v1 <= 0.0)
    end_s = np.where(x0 >= x1, 0.0, 1.0)
    end_x = np.maximum(x0, x1)
    return np.where(bracket, s, end_s), np.where(bracket, peak, end_x)
