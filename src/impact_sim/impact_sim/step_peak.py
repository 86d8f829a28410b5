"""The largest penetration and wall force *within* one simulator step, from its RK4 substeps.

A step of the simulator (:class:`impact_sim.stepper.Stepper`, one 1 ms publish period) records
the penetration x [m] and its rate ẋ [m/s] at every substep h [s]. The peak within the step is
the largest sample or, between the two substeps where ẋ turns from positive to non-positive,
the maximum of the cubic Hermite through their x and ẋ
(:func:`impact_dynamics.linear.hermite.hermite_peak`; error ≈ (ωh)⁴/384 of the peak for a contact
oscillation ω at substep h, about 1e-7 here). Contact onset and separation inside the step are
the Hermite's zero crossings (:func:`impact_dynamics.linear.hermite.hermite_root`). A 1 ms sample
misses the top of a pulse that lasts a few milliseconds; this does not. Plain floats: it runs
once per step at 1 kHz. No ROS import here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from impact_dynamics.linear.hermite import hermite_peak, hermite_root

from .contact import Wall


class StepPeak(NamedTuple):
    """The largest penetration and wall force within one step (a named tuple, built at 1 kHz).

    Attributes:
        penetration: largest x reached within the step [m] (may be < 0: no contact).
        time: when [s] (simulated time, the clock of :attr:`Stepper.time`).
        force: largest wall force f within the step [N]: f at the penetration peak for the
            ideal spring (exact), else the largest of that and the substep samples.
        force_time: when [s].
        onset_time: when x turned > 0 within the step [s] (Hermite between substeps); NaN
            when it did not.
        separation_time: when x turned ≤ 0 within the step [s]; NaN when it did not.
    """

    penetration: float
    time: float
    force: float
    force_time: float
    onset_time: float = math.nan
    separation_time: float = math.nan


def peak_of_samples(
    xs: list[float], vs: list[float], start: float, h: float, wall: Wall, uses_rate: bool
) -> StepPeak:
    """The :class:`StepPeak` of one step from x [m], ẋ [m/s] at its substeps.

    Args:
        xs, vs: x and ẋ at the start of the step and after each of its substeps.
        start: time of the first sample [s].
        h: substep [s].
        wall: the wall whose force f(x, ẋ) is reported.
        uses_rate: ``wall.uses_rate`` (f depends on ẋ: its peak is searched in the samples).
    """
    best, at = xs[0], 0.0
    onset = separation = math.nan
    # Fast path (free flight, most contact steps): the rate keeps its sign and x does too,
    # so there is no turning point and no crossing: the peak is the largest sample.
    monotone = min(vs) > 0.0 or max(vs) <= 0.0
    one_side = min(xs) > 0.0 or max(xs) <= 0.0
    steps = 0 if monotone and one_side else len(xs) - 1
    if not steps:
        best = max(xs)
        at = float(xs.index(best))
    for i in range(steps):
        x0, v0, x1, v1 = xs[i], vs[i], xs[i + 1], vs[i + 1]
        if v0 > 0.0 >= v1:
            s, x_peak = hermite_peak(x0, v0, x1, v1, h)
            if x_peak > best:
                best, at = x_peak, i + s
        if x1 > best:
            best, at = x1, float(i + 1)
        if (x0 > 0.0) != (x1 > 0.0):
            t_cross = start + (i + hermite_root(x0, v0, x1, v1, h)) * h
            if x1 > 0.0 and math.isnan(onset):
                onset = t_cross
            elif x1 <= 0.0 and math.isnan(separation):
                separation = t_cross
    force, force_at = wall.force(best, 0.0), at
    if uses_rate:  # the peak of f(x, ẋ) is not the peak of x: the samples
        for i, (x, v) in enumerate(zip(xs, vs, strict=True)):
            f = wall.force(x, v)
            if f > force:
                force, force_at = f, float(i)
    return StepPeak(best, start + at * h, force, start + force_at * h, onset, separation)
