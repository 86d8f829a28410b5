"""Lockstep stepping on demand: which command steps the simulation, and when it pauses.

In lockstep the simulator publishes state k and takes the step k → k+1 with the torque of the
first command stamped with state k — never with anything else: a late command is waited for,
however late (a stall is reported, see :meth:`LockstepRun.stalled`), so no executor, thread
count or machine load can change the physics, only how long it takes. The simulation runs only
while a run asked for lasts (:meth:`LockstepRun.run_steps`: by the run service, by a reset, at
start); then it pauses at its last state, and a command that answers that state is kept until
the next run starts. Paused, nothing steps and nothing is published: a lockstep simulator and
its controller left alone cost no CPU.

Pure bookkeeping in steps and wall-clock seconds; no ROS import.
"""

from __future__ import annotations

import math
from typing import Generic, TypeVar

Torque = TypeVar("Torque")


#: The latest sim time a state can have [ns]: its stamp (builtin_interfaces/Time) holds whole
#: seconds in an int32, so a run may not pause past 2³¹ − 1 s + 999 999 999 ns (68 years).
MAX_STAMP_NS = 2**31 * 1_000_000_000 - 1


def steps_for(
    period_ns: int, now_step: int, *, steps: int = 0, duration: float = 0.0, until: float = 0.0
) -> int:
    """The step a run request pauses at: ``steps`` more, or ``duration`` [s] more sim time
    (rounded to the nearest step, at least one), or up to sim time ``until`` [s] (rounded up to
    a step; at or before now: pause now). All zero (−0.0 too): pause now.

    Raises:
        ValueError: more than one given, a negative or non-finite value, or a pause past
            :data:`MAX_STAMP_NS` (the latest sim time a stamp holds, 2³¹ − 1 s + 999 999 999 ns).
    """
    given = [name for name, v in (("steps", steps), ("duration", duration), ("until", until)) if v]
    if len(given) > 1:
        raise ValueError(f"give at most one of steps, duration, until (got {', '.join(given)})")
    latest = MAX_STAMP_NS * 1e-9  # [s]
    for name, value in (("duration", duration), ("until", until)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be finite and >= 0 s, got {value!r}")
        if value > latest:  # refused before it is rounded to an int: 1e308 s would overflow
            raise ValueError(
                f"{name} {value!r} s is past the latest sim time a stamp holds ({latest:.0f} s)"
            )
    if steps < 0:
        raise ValueError(f"steps must be >= 0, got {steps}")
    if steps:
        name, pause = "steps", now_step + int(steps)
    elif duration:
        name, pause = "duration", now_step + max(1, round(duration * 1e9 / period_ns))
    elif until:
        name, pause = "until", max(now_step, math.ceil(round(until * 1e9) / period_ns))
    else:
        return now_step
    if pause * period_ns > MAX_STAMP_NS:
        raise ValueError(
            f"{name} would pause at t = {pause * period_ns * 1e-9:.0f} s, past the latest sim "
            f"time a stamp holds ({latest:.0f} s)"
        )
    return pause


class LockstepRun(Generic[Torque]):
    """The lockstep run: the command kept for the current state and the step to pause at.

    Attributes:
        pause_step: the run lasts while the simulator's step count is below it.
        stalls: waits for a command that lasted longer than the stall timeout.
    """

    def __init__(self, stall_timeout: float) -> None:
        self.stall_timeout = float(stall_timeout)
        self.pause_step = 0
        self.stalls = 0
        self._pending: Torque | None = None
        self._waiting_since = math.inf
        self._reported = 0

    # --- commands --------------------------------------------------------------------------
    def offer(self, tau: Torque) -> None:
        """A command stamped with the current state: kept if it is the first one (later ones
        for the same state are answers already had, e.g. a controller's timeout command)."""
        if self._pending is None:
            self._pending = tau

    def take(self, step: int) -> Torque | None:
        """The torque of the step from state ``step``, or None (no command yet, or paused).
        Taken once: the next state needs a command of its own."""
        if self._pending is None or step >= self.pause_step:
            return None
        tau, self._pending = self._pending, None
        return tau

    def new_state(self, step: int, now: float) -> None:
        """State ``step`` was published at wall time ``now`` [s]: its command is awaited."""
        self._pending = None
        self._reported = 0
        self._waiting_since = now if step < self.pause_step else math.inf

    # --- runs ------------------------------------------------------------------------------
    def run_until(self, pause_step: int, step: int, now: float) -> None:
        """Run from state ``step`` until ``pause_step`` (at or before it: pause now)."""
        self.pause_step = max(int(pause_step), step)
        running = step < self.pause_step
        if running and self._waiting_since == math.inf:
            self._waiting_since = now
        elif not running:
            self._waiting_since = math.inf

    def paused(self, step: int) -> bool:
        """True when state ``step`` is where the current run ends."""
        return step >= self.pause_step

    def stalled(self, now: float) -> float | None:
        """The wait [s] for the current state's command when it just passed the stall timeout
        or twice the wait of the last report (counted once per state in :attr:`stalls`),
        else None. Paused is not a stall."""
        waited = now - self._waiting_since
        # reported at 1, 2, 4, 8, ... stall timeouts: loud, not a flood
        if self._pending is not None or not waited > self.stall_timeout * 2**self._reported:
            return None
        self._reported += 1
        if self._reported == 1:
            self.stalls += 1
        return waited

    def waiting(self, now: float) -> float:
        """How long [s] the current state's command has been awaited (0 when not running)."""
        return max(0.0, now - self._waiting_since) if self._waiting_since < math.inf else 0.0
