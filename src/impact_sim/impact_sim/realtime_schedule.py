"""The realtime mode's wall-clock schedule: which simulation steps are due at a given instant.

Step k is due at ``start + k × period`` (wall seconds, ``time.monotonic``). At each timer tick
the schedule runs every step due since the last tick, so the simulation keeps
``steps = elapsed / period`` however late a tick comes; a step run more than one period after
it was due counts as late. More than ``max_catch_up`` steps behind, the schedule slips: the
oldest of those steps are skipped (counted, not run). Pure: no ROS, no clock of its own; the
simulator node feeds it ``time.monotonic()``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: Most steps the realtime timer runs in one tick to catch up; beyond that the schedule slips.
MAX_CATCH_UP_STEPS = 20


@dataclass
class RealtimeSchedule:
    """Steps due on a wall clock, and the rate achieved.

    Attributes:
        period: wall time per step [s] (the publish period over the real-time factor).
        start: wall time step 0 was due [s].
        max_catch_up: most steps one tick runs.
        scheduled: steps taken from the schedule so far (run, skipped, or used by a reset).
    """

    period: float
    start: float
    max_catch_up: int = MAX_CATCH_UP_STEPS
    scheduled: int = 0
    _window: tuple[float, int] = field(default=(0.0, 0), repr=False)

    def __post_init__(self) -> None:
        if not self.period > 0.0:
            raise ValueError(f"period must be > 0, got {self.period}")
        if self.max_catch_up < 1:
            raise ValueError(f"max_catch_up must be >= 1, got {self.max_catch_up}")
        self._window = (self.start, self.scheduled)

    def tick(self, now: float) -> tuple[int, list[bool]]:
        """The steps to run at wall time ``now`` [s], taken from the schedule.

        Returns:
            (steps skipped because the schedule slipped, one flag per step to run now: True
            when that step is late, i.e. run more than a period after it was due).
        """
        behind = int((now - self.start) / self.period) - self.scheduled
        skipped = 0
        if behind > self.max_catch_up:
            skipped = behind - self.max_catch_up
            self.scheduled += skipped
            behind = self.max_catch_up
        late = []
        for _ in range(max(behind, 0)):
            self.scheduled += 1
            late.append(now - (self.start + self.scheduled * self.period) > self.period)
        return skipped, late

    def use_slot(self) -> None:
        """A step taken outside the timer (a reset's own state) uses the next slot."""
        self.scheduled += 1

    def achieved_rate(self, now: float, report_period: float) -> float | None:
        """Steps per wall second since the last report, once ``report_period`` [s] has passed
        since it (then a new report window starts); None before."""
        start, count = self._window
        if now - start < report_period:
            return None
        self._window = (now, self.scheduled)
        return (self.scheduled - count) / (now - start)
