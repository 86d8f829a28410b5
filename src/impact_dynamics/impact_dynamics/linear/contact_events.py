"""The first contact of a linear impact model, followed substep by substep: onset, peak and
separation, each located exactly inside its substep (shared by the models linearised once,
:mod:`.sampled_simulation`, and along their path, :mod:`.path_impact`).

Between two substeps the model's state z moves by the exact solution of its linear ODE,
``advance(z, inside, σ)`` (in contact or free); ``observe(z)`` gives the penetration x [m] and
its rate ẋ [m/s] (x > 0 is contact); ``find(z, inside, which)`` the σ ∈ (0, h] [s] where x
(``which`` 0) or ẋ (1) crosses zero from z. Contact begins where x crosses zero upwards, the
peak is where ẋ crosses zero downwards (or the largest x seen at a substep), and the contact
ends where x crosses zero downwards: the result is a :class:`LinearImpact`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LinearImpact:
    """One impact as the linear model predicts it (times from the start of the simulation).

    Attributes:
        peak_penetration: largest x [m].
        time_of_peak: when it is reached [s].
        peak_force: K_e x at the peak [N] (ideal spring wall).
        contact_start: first time x > 0 [s] (0 when the tip starts on the wall moving in).
        contact_duration: contact start to separation [s]; ``math.inf`` when the tip has not
            left the wall within the horizon.
        separated: the tip left the wall within the horizon.
        separation_velocity: outward speed −ẋ at separation [m/s] (0 when not separated).
        restitution: separation_velocity / approach speed ẋ at contact onset.
    """

    peak_penetration: float
    time_of_peak: float
    peak_force: float
    contact_start: float
    contact_duration: float
    separated: bool
    separation_velocity: float
    restitution: float

    def as_dict(self) -> dict[str, float | bool | None]:
        """JSON-friendly dict (inf → None)."""
        out: dict[str, float | bool | None] = {}
        for key, value in self.__dict__.items():
            out[key] = None if isinstance(value, float) and not math.isfinite(value) else value
        return out


Observe = Callable[[np.ndarray], tuple[float, float]]
Advance = Callable[[np.ndarray, bool, float], np.ndarray]
Find = Callable[[np.ndarray, bool, int], float]


class ContactEvents:
    """Onset, peak and separation of the first contact (see the module docstring).

    Args:
        wall_stiffness: K_e [N/m] (the peak force is K_e x at the peak).
        x0, v0: penetration [m] and its rate [m/s] at t = 0.

    Raises:
        ValueError: the tip starts on the wall without moving into it.
    """

    def __init__(self, wall_stiffness: float, x0: float, v0: float) -> None:
        if x0 >= 0.0 and not v0 > 0.0:
            raise ValueError("the tip is on the wall but not moving into it (x' <= 0)")
        self.wall_stiffness = wall_stiffness
        self.contact = x0 >= 0.0
        self.contact_start = 0.0 if self.contact else math.nan
        self.speed_in = v0 if self.contact else math.nan
        self.peak, self.t_peak = (x0, 0.0) if self.contact else (-math.inf, math.nan)
        self._peak_found = False

    def substep(
        self,
        z: np.ndarray,
        z_next: np.ndarray,
        t: float,
        h: float,
        flows: tuple[Observe, Advance, Find],
        at_onset: Callable[[np.ndarray], None] | None = None,
    ) -> tuple[np.ndarray, LinearImpact | None]:
        """The substep [t, t + h] [s] from z to ``z_next`` (the free or contact flow, as
        :attr:`contact` was at t).

        Returns the state at t + h to go on from (the contact flow after an onset inside the
        substep; ``at_onset`` may adjust the state at the onset first) and the impact, when the
        tip left the wall in this substep (then stop).
        """
        observe, advance, find = flows
        x0, v0 = observe(z)
        x1, v1 = observe(z_next)
        if not self.contact:
            if x1 > 0.0:  # contact onset inside this substep
                sigma = find(z, False, 0)
                z_on = advance(z, False, sigma)
                if at_onset is not None:
                    at_onset(z_on)
                self.contact = True
                if math.isnan(self.contact_start):  # the first contact (not a later one)
                    self.contact_start, self.speed_in = t + sigma, observe(z_on)[1]
                if not self.peak > 0.0:
                    self.peak, self.t_peak = 0.0, t + sigma
                z_next = advance(z_on, True, h - sigma)
            return z_next, None
        if not self._peak_found and v0 > 0.0 >= v1:
            sigma = find(z, True, 1)
            x_peak = observe(advance(z, True, sigma))[0]
            if x_peak > self.peak:
                self.peak, self.t_peak = x_peak, t + sigma
            self._peak_found = True
        elif x1 > self.peak:
            self.peak, self.t_peak = x1, t + h
        if x1 <= 0.0 < x0:  # separation inside this substep
            sigma = find(z, True, 0)
            v_out = max(-observe(advance(z, True, sigma))[1], 0.0)
            return z_next, self._impact(t + sigma - self.contact_start, v_out)
        return z_next, None

    def leave_wall(self) -> None:
        """Go on after a separation: the tip is free again; a later contact is followed as the
        first was, the largest penetration of all of them kept as the peak."""
        self.contact, self._peak_found = False, False

    def unseparated(self, horizon: float) -> LinearImpact:
        """The impact when the horizon [s] ended before the tip left the wall.

        Raises:
            ValueError: the tip never reached the wall.
        """
        if not self.contact:
            raise ValueError(f"the tip does not reach the wall within {horizon} s")
        return self._impact(math.inf, 0.0)

    def _impact(self, duration: float, v_out: float) -> LinearImpact:
        separated = math.isfinite(duration)
        return LinearImpact(
            peak_penetration=self.peak,
            time_of_peak=self.t_peak,
            peak_force=self.wall_stiffness * self.peak,
            contact_start=self.contact_start,
            contact_duration=duration,
            separated=separated,
            separation_velocity=v_out,
            restitution=v_out / self.speed_in if separated else 0.0,
        )
