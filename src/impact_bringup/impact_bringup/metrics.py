"""What one recorded impact measured: peak penetration, its time, peak force, contact duration."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class ImpactMetrics:
    """Measured on the simulator's 1 ms contact samples.

    Attributes:
        peak_penetration: largest penetration [m] (3-point parabola through the largest sample).
        time_of_peak: its time after the reset [s].
        peak_force: largest wall force sample [N].
        contact_duration: time from first contact to separation [s] (linear interpolation of the
            zero crossing); NaN when the tip never separated within the window.
        separated: the tip left the wall within the window.
        samples: number of contact samples used.
    """

    peak_penetration: float
    time_of_peak: float
    peak_force: float
    contact_duration: float
    separated: bool
    samples: int

    def as_dict(self) -> dict[str, float | bool | int | None]:
        """JSON-friendly dict (NaN → None)."""
        return {
            k: (None if isinstance(v, float) and math.isnan(v) else v)
            for k, v in asdict(self).items()
        }


def impact_metrics(t: np.ndarray, penetration: np.ndarray, force: np.ndarray) -> ImpactMetrics:
    """Metrics of one impact from sampled penetration [m] and force [N] at times t [s].

    Raises:
        ValueError: fewer than 3 samples, mismatched lengths or no contact at all.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(penetration, dtype=float)
    f = np.asarray(force, dtype=float)
    if not (len(t) == len(x) == len(f)) or len(t) < 3:
        raise ValueError(f"need >= 3 aligned samples, got {len(t)}, {len(x)}, {len(f)}")
    inside = x > 0.0
    if not inside.any():
        raise ValueError("the tip never touched the wall in this window")
    k = int(np.argmax(x))
    peak, t_peak = float(x[k]), float(t[k])
    if 0 < k < len(x) - 1:
        # Vertex of the parabola through the three samples around the maximum.
        x0, x1, x2 = x[k - 1], x[k], x[k + 1]
        denom = x0 - 2.0 * x1 + x2
        if denom < 0.0:
            step = 0.5 * (x0 - x2) / denom
            dt = 0.5 * (t[k + 1] - t[k - 1])
            peak = float(x1 - 0.25 * (x0 - x2) * step)
            t_peak = float(t[k] + step * dt)
    first = int(np.argmax(inside))
    t_start = float(t[first])
    if first > 0:
        t_start = _crossing(t[first - 1], t[first], x[first - 1], x[first])
    after = np.nonzero(~inside[k:])[0]
    if after.size:
        j = k + int(after[0])
        t_end = _crossing(t[j - 1], t[j], x[j - 1], x[j])
        duration, separated = t_end - t_start, True
    else:
        duration, separated = math.nan, False
    return ImpactMetrics(peak, t_peak, float(f.max()), duration, separated, len(t))


def _crossing(t0: float, t1: float, x0: float, x1: float) -> float:
    """Time where the line through (t0, x0), (t1, x1) crosses x = 0."""
    if x1 == x0:
        return float(t1)
    return float(t0 + (t1 - t0) * x0 / (x0 - x1))
