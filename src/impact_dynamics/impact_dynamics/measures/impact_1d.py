"""Closed-form solution of the paper's scalar impact model (eq. 35).

    ẍ + a ẋ + c x = 0,   x(0) = 0,   ẋ(0) = v₀ > 0   (x: penetration [m], a [1/s], c [1/s²])

valid while the tip is in the wall (x ≥ 0). With ω² = c and Δ = a² − 4c:

- under-damped (Δ < 0): ω_d = √(c − a²/4), x = (v₀/ω_d) e^(−a t/2) sin(ω_d t);
  peak at t_p = atan2(2 ω_d, a)/ω_d, separation (x back to 0) at π/ω_d;
- critically damped (Δ = 0): x = v₀ t e^(−a t/2), peak at t_p = 2/a, never separates;
- over-damped (Δ > 0): r₁,₂ = (−a ± √Δ)/2, x = v₀ (e^(r₁ t) − e^(r₂ t))/(r₁ − r₂);
  peak at t_p = ln(r₂/r₁)/(r₁ − r₂), never separates (the tip "stays sunk", Section 5.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Relative band |Δ| ≤ tol · max(a², 4c) treated as critical damping.
CRITICAL_TOLERANCE = 1e-9


@dataclass(frozen=True)
class ImpactPrediction:
    """Prediction of the 1-D model.

    Attributes:
        regime: "underdamped", "critical" or "overdamped".
        peak_penetration: x at its maximum [m].
        time_to_peak: t_p [s].
        separation_time: time x returns to 0 [s]; ``math.inf`` when it never does.
        damping_ratio: ζ = a / (2 √c).
    """

    regime: str
    peak_penetration: float
    time_to_peak: float
    separation_time: float
    damping_ratio: float

    def peak_force(self, wall_stiffness: float) -> float:
        """K_e x_peak [N] for wall stiffness K_e [N/m]."""
        return float(wall_stiffness) * self.peak_penetration


def predict_impact(a: float, c: float, v0: float) -> ImpactPrediction:
    """Peak penetration, time of peak and separation time of eq. 35.

    Args:
        a: effective damping a_x [1/s], ≥ 0.
        c: c_x = K_e / m [1/s²], > 0.
        v0: approach speed into the wall [m/s], ≥ 0.

    Raises:
        ValueError: non-finite inputs, c ≤ 0, a < 0 or v0 < 0.
    """
    for name, value in (("a", a), ("c", c), ("v0", v0)):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    if c <= 0.0:
        raise ValueError(f"c must be > 0 (a wall with stiffness), got {c}")
    if a < 0.0:
        raise ValueError(f"a must be >= 0, got {a}")
    if v0 < 0.0:
        raise ValueError(f"v0 must be >= 0, got {v0}")
    zeta = a / (2.0 * math.sqrt(c))
    disc = a * a - 4.0 * c
    if abs(disc) <= CRITICAL_TOLERANCE * max(a * a, 4.0 * c):
        t_peak = 2.0 / a
        return ImpactPrediction("critical", v0 * t_peak * math.exp(-1.0), t_peak, math.inf, zeta)
    if disc < 0.0:
        wd = math.sqrt(-disc) / 2.0
        t_peak = math.atan2(2.0 * wd, a) / wd
        x_peak = v0 / wd * math.exp(-0.5 * a * t_peak) * math.sin(wd * t_peak)
        return ImpactPrediction("underdamped", x_peak, t_peak, math.pi / wd, zeta)
    root = math.sqrt(disc)
    r1, r2 = (-a + root) / 2.0, (-a - root) / 2.0
    t_peak = math.log(r2 / r1) / (r1 - r2)
    x_peak = v0 * (math.exp(r1 * t_peak) - math.exp(r2 * t_peak)) / (r1 - r2)
    return ImpactPrediction("overdamped", x_peak, t_peak, math.inf, zeta)


def peak_penetration_batch(a: np.ndarray, c: np.ndarray, v0: float) -> np.ndarray:
    """Peak x of ẍ + a ẋ + c x = 0, x(0) = 0, ẋ(0) = v₀ (eq. 35), elementwise [m].

    The batch form of :func:`predict_impact` (same regimes and critical band; a test
    compares the two): underdamped x_p = v₀/ω_d e^{−a t_p/2} sin(ω_d t_p) with
    t_p = atan2(2ω_d, a)/ω_d; overdamped x_p = v₀ (e^{r₁t_p} − e^{r₂t_p})/(r₁ − r₂) with
    t_p = ln(r₂/r₁)/(r₁ − r₂); critical x_p = 2 v₀/(a e).

    Args:
        a: a_x ≥ 0 [1/s]; c: c_x > 0 [1/s²]; v0: approach speed ≥ 0 [m/s].
    """
    a = np.asarray(a, dtype=float)
    c = np.asarray(c, dtype=float)
    disc = a * a - 4.0 * c
    critical = np.abs(disc) <= CRITICAL_TOLERANCE * np.maximum(a * a, 4.0 * c)
    with np.errstate(all="ignore"):
        wd = 0.5 * np.sqrt(np.maximum(-disc, 0.0))
        t_under = np.arctan2(2.0 * wd, a) / wd
        x_under = np.exp(-0.5 * a * t_under) * np.sin(wd * t_under) / wd
        root = np.sqrt(np.maximum(disc, 0.0))
        r1, r2 = 0.5 * (-a + root), 0.5 * (-a - root)
        t_over = np.log(r2 / r1) / (r1 - r2)
        x_over = (np.exp(r1 * t_over) - np.exp(r2 * t_over)) / (r1 - r2)
        x_crit = 2.0 / (a * math.e)
    x = np.where(critical, x_crit, np.where(disc < 0.0, x_under, x_over))
    return v0 * x
