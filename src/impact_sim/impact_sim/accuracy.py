"""Accuracy of the fixed-step simulator against an independent high-accuracy integration.

The reference integrates the same equations (eq. 21 with the wall force) with scipy's
``solve_ivp`` (DOP853, tight tolerances), through a different code path (ArmModel's
``forward_dynamics``, ``jacobian`` and ``tip_position``) and with event detection at contact
onset, at the penetration peak (ẋ = 0) and at separation, so the non-smooth wall force never sits
inside one integration step. Both sides report the same :class:`ImpactTimes` of one impact (the
main job's measured metrics are :class:`impact_bringup.metrics.ImpactMetrics`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from impact_dynamics import ArmModel

from .contact import Wall
from .stepper import Stepper


@dataclass(frozen=True)
class ImpactTimes:
    """One impact seen along the wall normal: its peak and when contact starts and ends.

    Attributes:
        peak_penetration: largest x [m].
        time_of_peak: when it happens [s].
        contact_start: first time x > 0 [s].
        contact_end: first time x returns to 0 afterwards [s] (nan if still in contact).
    """

    peak_penetration: float
    time_of_peak: float
    contact_start: float
    contact_end: float

    @property
    def duration(self) -> float:
        """contact_end − contact_start [s]."""
        return self.contact_end - self.contact_start


class _Reference:
    """The reference integration of eq. 21 with the wall force: DOP853 at tolerances ``rtol``
    and ``atol`` through ArmModel's ``forward_dynamics``, ``jacobian`` and ``tip_position`` (no
    code shared with the stepper), on the state y = (θ [rad], θ̇ [rad/s]).

    Its events for ``solve_ivp``: :attr:`touch` (x rises through 0), :attr:`separate` (x falls
    through 0), both terminal, and :attr:`peak` (ẋ falls through 0).
    """

    def __init__(self, arm: ArmModel, wall: Wall, rtol: float, atol: float) -> None:
        self.arm, self.wall, self.n = arm, wall, arm.n
        self.normal = np.asarray(wall.normal)
        self.rtol, self.atol = rtol, atol
        self.touch = self._event(self.penetration, 1.0, terminal=True)
        self.separate = self._event(self.penetration, -1.0, terminal=True)
        self.peak = self._event(self.rate, -1.0, terminal=False)

    def penetration(self, y: np.ndarray) -> float:
        """x [m] at y."""
        return self.wall.penetration(self.arm.tip_position(y[: self.n]))

    def rate(self, y: np.ndarray) -> float:
        """ẋ [m/s] at y."""
        return self.wall.penetration_rate(self.arm.jacobian(y[: self.n]) @ y[self.n :])

    def solve(
        self,
        in_contact: bool,
        tau: np.ndarray,
        span: tuple[float, float],
        y0: np.ndarray,
        events: Callable | tuple[Callable, ...],
    ) -> Any:
        """``solve_ivp`` over ``span`` [s] from y0 with the torque τ [N m] held, the wall force
        on or off."""
        from scipy.integrate import solve_ivp

        n, arm, wall, normal = self.n, self.arm, self.wall, self.normal

        def f(_t: float, y: np.ndarray) -> np.ndarray:
            q, dq = y[:n], y[n:]
            force = None
            if in_contact:
                force = wall.force(max(self.penetration(y), 0.0), self.rate(y)) * normal
            return np.concatenate([dq, arm.forward_dynamics(q, dq, tau, force)])

        return solve_ivp(
            f, span, y0, method="DOP853", rtol=self.rtol, atol=self.atol, events=events
        )

    @staticmethod
    def _event(
        value: Callable[[np.ndarray], float], direction: float, *, terminal: bool
    ) -> Callable[[float, np.ndarray], float]:
        def event(_t: float, y: np.ndarray) -> float:
            return value(y)

        event.terminal = terminal
        event.direction = direction
        return event


def reference_impact(
    arm: ArmModel,
    wall: Wall,
    q0: np.ndarray,
    dq0: np.ndarray,
    *,
    t_end: float = 0.2,
    rtol: float = 1e-12,
    atol: float = 1e-14,
) -> ImpactTimes:
    """Metrics of the first impact with zero joint torque, by DOP853 with event detection.

    Raises:
        RuntimeError: the integration failed or no impact happened before ``t_end``.
    """
    ref = _Reference(arm, wall, rtol, atol)
    zero = np.zeros(arm.n)
    y0 = np.concatenate([q0, dq0]).astype(float)
    t0 = 0.0
    if not (ref.penetration(y0) >= 0.0 and ref.rate(y0) > 0.0):
        free = ref.solve(False, zero, (0.0, t_end), y0, ref.touch)
        if free.status != 1:
            raise RuntimeError(f"no contact before t = {t_end} s ({free.message})")
        t0, y0 = float(free.t_events[0][0]), free.y_events[0][0]
    hit = ref.solve(True, zero, (t0, t_end), y0, (ref.separate, ref.peak))
    if hit.status < 0 or len(hit.t_events[1]) == 0:
        raise RuntimeError(f"reference integration found no peak ({hit.message})")
    t_peak = float(hit.t_events[1][0])
    x_peak = ref.penetration(hit.y_events[1][0])
    t_sep = float(hit.t_events[0][0]) if len(hit.t_events[0]) else math.nan
    return ImpactTimes(x_peak, t_peak, t0, t_sep)


def metrics_from_samples(t: np.ndarray, x: np.ndarray, x_rate: np.ndarray) -> ImpactTimes:
    """Metrics of the first impact from samples of x [m] and ẋ [m/s] at times t [s].

    Crossings of x = 0 are interpolated linearly (the spring force, hence the curvature of x,
    vanishes there); the peak is where ẋ crosses zero, its value from the cubic Hermite
    interpolant of x through the two samples around it.

    Raises:
        ValueError: no contact or no peak in the samples.
    """
    inside = np.flatnonzero(x > 0.0)
    if inside.size == 0:
        raise ValueError("no contact in the samples")
    i = int(inside[0])
    start = float(t[0]) if i == 0 else _linear_root(t, x, i - 1)
    turning = np.flatnonzero((x_rate[i:-1] > 0.0) & (x_rate[i + 1 :] <= 0.0))
    if turning.size == 0:
        raise ValueError("no penetration peak in the samples")
    k = i + int(turning[0])
    t_peak = _linear_root(t, x_rate, k)
    h = t[k + 1] - t[k]
    s = (t_peak - t[k]) / h
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    x_peak = h00 * x[k] + h10 * h * x_rate[k] + h01 * x[k + 1] + h11 * h * x_rate[k + 1]
    outside = np.flatnonzero(x[k:] <= 0.0)
    end = _linear_root(t, x, k + int(outside[0]) - 1) if outside.size else math.nan
    return ImpactTimes(float(x_peak), float(t_peak), start, end)


def _linear_root(t: np.ndarray, y: np.ndarray, k: int) -> float:
    """Zero of the line through (t[k], y[k]) and (t[k+1], y[k+1])."""
    return float(t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k]))


def simulated_impact(
    arm: ArmModel,
    wall: Wall,
    q0: np.ndarray,
    dq0: np.ndarray,
    *,
    substep: float = 1e-4,
    t_end: float = 0.1,
) -> ImpactTimes:
    """Metrics of the first impact as the simulator's RK4 stepper integrates it (zero torque).

    Samples every substep: the integration is the same as with 1 ms publish periods, only the
    read-out is finer.
    """
    stepper = Stepper(arm, wall, period=substep, substep=substep, max_penetration=1.0)
    stepper.set_state(q0, dq0)
    count = round(t_end / substep)
    t = np.empty(count + 1)
    x = np.empty(count + 1)
    v = np.empty(count + 1)
    zero = np.zeros(arm.n)
    for i in range(count + 1):
        if i:
            stepper.step(zero)
        r = stepper.reading()
        t[i], x[i], v[i] = stepper.time, r.penetration, r.normal_velocity
    return metrics_from_samples(t, x, v)


def reference_controlled_impact(
    arm: ArmModel,
    wall: Wall,
    q0: np.ndarray,
    dq0: np.ndarray,
    torque: Callable[[np.ndarray, np.ndarray], np.ndarray],
    *,
    period: float = 1e-3,
    t_end: float = 0.1,
    rtol: float = 1e-12,
    atol: float = 1e-14,
) -> ImpactTimes:
    """Metrics of the first impact under a sampled controller, by DOP853 with event detection.

    Every ``period`` [s] the torque ``torque(q, dq)`` [N m] is evaluated at the current state
    and held until the next sample (the 1 kHz controller in lockstep with the simulator). Each
    period is integrated separately, the wall force switched on and off at the events x = 0,
    so neither the torque change nor the non-smooth wall force sits inside an integration step.
    The full nonlinear dynamics (eq. 21 with the wall force) through ArmModel's
    ``forward_dynamics``, ``jacobian`` and ``tip_position``: no code shared with the stepper.

    Raises:
        RuntimeError: an integration failed, or no contact or no peak before ``t_end``.
    """
    ref = _Reference(arm, wall, rtol, atol)
    n, penetration = arm.n, ref.penetration
    y = np.concatenate([q0, dq0]).astype(float)
    t = 0.0
    contact = penetration(y) >= 0.0 and ref.rate(y) > 0.0
    start = 0.0 if contact else math.nan
    x_peak, t_peak = (penetration(y), 0.0) if contact else (-math.inf, math.nan)
    for k in range(round(t_end / period)):
        tau = np.asarray(torque(y[:n], y[n:]), dtype=float)
        t_next = (k + 1) * period
        while t < t_next:
            events = (ref.separate, ref.peak) if contact else ref.touch
            sol = ref.solve(contact, tau, (t, t_next), y, events)
            if sol.status < 0:
                raise RuntimeError(f"reference integration failed: {sol.message}")
            if contact:
                for tp, yp in zip(sol.t_events[1], sol.y_events[1], strict=True):
                    if penetration(yp) > x_peak:
                        x_peak, t_peak = penetration(yp), float(tp)
                x_end = penetration(sol.y[:, -1])
                if x_end > x_peak:
                    x_peak, t_peak = x_end, float(sol.t[-1])
            if sol.status == 1:  # crossed x = 0: switch the wall force
                t, y = float(sol.t_events[0][0]), sol.y_events[0][0]
                if contact:
                    return ImpactTimes(x_peak, t_peak, start, t)
                contact, start = True, t
                x_peak, t_peak = 0.0, t
            else:
                t, y = t_next, sol.y[:, -1]
    if not contact or not math.isfinite(t_peak):
        raise RuntimeError(f"no impact before t = {t_end} s")
    return ImpactTimes(x_peak, t_peak, start, math.nan)
