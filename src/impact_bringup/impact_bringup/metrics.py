"""What one recorded impact measured: peak penetration, its time, peak force, contact duration.

From the simulator's 1 ms contact samples. The peak is exact when the samples carry the
simulator's within-step peaks (ContactState ``peak_penetration``, ``peak_penetration_time``,
``peak_force``: found from the RK4 substeps); without them it is the vertex of the parabola
through the three samples around the largest, which measures a pulse of a few milliseconds low
(8.6 % at h1 = 20 in the main job). Contact onset and separation are the zero crossings of the
cubic Hermite through two samples' penetration and rate when the rate is given, else of the line.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from impact_dynamics.linear.hermite import hermite_root


@dataclass(frozen=True)
class ImpactMetrics:
    """Measured on the simulator's 1 ms contact samples.

    Attributes:
        peak_penetration: largest penetration [m]: the largest within-step peak when given,
            else the 3-point parabola through the largest sample.
        time_of_peak: its time after the reset [s].
        peak_force: largest wall force [N] (within-step peaks when given, else samples).
        contact_duration: time from first contact to separation [s] (zero crossings of the
            Hermite cubic, or the line without rates); NaN when the tip never separated within
            the window.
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


def impact_metrics(
    t: np.ndarray,
    penetration: np.ndarray,
    force: np.ndarray,
    *,
    rate: np.ndarray | None = None,
    step_peaks: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    step_crossings: tuple[np.ndarray, np.ndarray] | None = None,
) -> ImpactMetrics:
    """Metrics of one impact from sampled penetration [m] and force [N] at times t [s].

    Args:
        rate: the penetration rate ẋ [m/s] at the same samples (for Hermite crossings).
        step_peaks: (peak penetration [m], its time [s] on the clock of ``t``, peak force [N])
            within the step ending at each sample, as the simulator reports them.
        step_crossings: (contact onset time, separation time) [s] within the step ending at
            each sample, on the clock of ``t``, NaN where none: contact start and end from
            them (exact, even for a contact shorter than a sample period).

    Raises:
        ValueError: fewer than 3 samples, mismatched lengths or no contact at all.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(penetration, dtype=float)
    f = np.asarray(force, dtype=float)
    v = None if rate is None else np.asarray(rate, dtype=float)
    extra = [] if step_peaks is None else [np.asarray(a, dtype=float) for a in step_peaks]
    lengths = {len(t), len(x), len(f), *(len(a) for a in extra), *(() if v is None else (len(v),))}
    if len(lengths) != 1 or len(t) < 3:
        raise ValueError(f"need >= 3 aligned samples, got {len(t)}, {len(x)}, {len(f)}")
    inside = x > 0.0
    if step_peaks is not None:
        inside |= extra[0] > 0.0
    if not inside.any():
        raise ValueError("the tip never touched the wall in this window")
    k = int(np.argmax(x))
    if step_peaks is not None:
        j = int(np.argmax(extra[0]))
        peak, t_peak, peak_force = float(extra[0][j]), float(extra[1][j]), float(extra[2].max())
    else:
        peak, t_peak, peak_force = float(x[k]), float(t[k]), float(f.max())
        if 0 < k < len(x) - 1:
            # Vertex of the parabola through the three samples around the maximum.
            x0, x1, x2 = x[k - 1], x[k], x[k + 1]
            denom = x0 - 2.0 * x1 + x2
            if denom < 0.0:
                step = 0.5 * (x0 - x2) / denom
                dt = 0.5 * (t[k + 1] - t[k - 1])
                peak = float(x1 - 0.25 * (x0 - x2) * step)
                t_peak = float(t[k] + step * dt)
    if step_crossings is not None:
        onsets, ends = (np.asarray(a, dtype=float) for a in step_crossings)
        starts = [*onsets[np.isfinite(onsets)].tolist(), *t[x > 0.0][:1].tolist()]
        if step_peaks is not None and (extra[0] > 0.0).any():
            # the first step that went in, without an onset inside it: it started in contact
            # (x at its start a rounding error above 0, seen by the stepper, not the reading)
            j = int(np.argmax(extra[0] > 0.0))
            if not np.isfinite(onsets[j]):
                starts.append(float(t[j - 1] if j > 0 else t[j]))
        t_start = min(starts) if starts else t_peak
        later = ends[np.isfinite(ends) & (ends >= t_peak)]
        separated = later.size > 0
        duration = float(later.min()) - t_start if separated else math.nan
        return ImpactMetrics(peak, t_peak, peak_force, duration, separated, len(t))
    first = int(np.argmax(x > 0.0)) if (x > 0.0).any() else k
    t_start = float(t[first])
    if first > 0:
        t_start = _crossing(t, x, v, first - 1)
    after = np.nonzero(~(x[k:] > 0.0))[0]
    if after.size:
        j = k + int(after[0])
        t_end = _crossing(t, x, v, j - 1)
        duration, separated = t_end - t_start, True
    else:
        duration, separated = math.nan, False
    return ImpactMetrics(peak, t_peak, peak_force, duration, separated, len(t))


def _crossing(t: np.ndarray, x: np.ndarray, v: np.ndarray | None, i: int) -> float:
    """Time where x crosses 0 between samples i and i + 1: the Hermite cubic through their x
    and ẋ when the rates are given, else the line."""
    t0, t1, x0, x1 = float(t[i]), float(t[i + 1]), float(x[i]), float(x[i + 1])
    if v is None:
        return _line_crossing(t0, t1, x0, x1)
    s = hermite_root(x0, float(v[i]), x1, float(v[i + 1]), t1 - t0)
    return t0 + s * (t1 - t0)


def _line_crossing(t0: float, t1: float, x0: float, x1: float) -> float:
    """Time where the line through (t0, x0), (t1, x1) crosses x = 0."""
    if x1 == x0:
        return float(t1)
    return float(t0 + (t1 - t0) * x0 / (x0 - x1))
