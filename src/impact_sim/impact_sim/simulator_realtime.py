"""The simulator node's realtime mode: the wall-clock timer that keeps the step count on time.

A mixin of :class:`impact_sim.simulator_node.SimulatorNode` (its state and publishers are the
node's): ``steps = elapsed × real_time_factor / period``, missed steps caught up (each counted
as late when run more than a period after it was due, :mod:`.realtime_schedule`), the latest
command held while its stamp is younger than ``command_timeout`` (sim time), else zero torque
(counted in ``timeout_steps``). ``realtime_priority`` > 0 puts the timer's thread under
SCHED_FIFO (opt-in).
"""

from __future__ import annotations

import os
import time

import numpy as np


class RealtimeMode:
    """The realtime timer's callbacks (mixed into the simulator node)."""

    def _held_command(self) -> np.ndarray:
        """Realtime: the latest command while younger than command_timeout, else zero."""
        if (
            self._command_stamp_ns < 0
            or self.stamp_ns - self._command_stamp_ns > self._command_timeout_ns
        ):
            self.timeout_steps += 1
            return self._zero
        return self._command

    def _raise_priority(self) -> None:
        """Once, in the thread that runs the timer: SCHED_FIFO at ``realtime_priority``.

        A woken SCHED_FIFO thread preempts every normally scheduled one at once; on a loaded
        machine that is what keeps the timer callback from waiting a whole period for a core.
        """
        priority, self._priority = self._priority, 0
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (OSError, AttributeError) as exc:  # no permission, or not Linux
            self.get_logger().warning(
                f"realtime_priority {priority}: SCHED_FIFO refused ({exc}); normal scheduling"
            )
            return
        self.get_logger().info(f"timer thread runs SCHED_FIFO at priority {priority}")

    def _on_realtime_timer(self) -> None:
        if self._priority:
            self._raise_priority()
        now = time.monotonic()
        skipped, late = self._schedule.tick(now)
        self.late_steps += skipped  # the schedule slipped: those steps are lost, not run
        for is_late in late:
            self.late_steps += int(is_late)
            self._advance(self._held_command())
        rate = self._schedule.achieved_rate(now, self._rate_report_period)
        if rate is not None:
            self.achieved_rate = rate
            self.get_logger().info(
                f"achieved {self.achieved_rate:.1f} steps/s (target "
                f"{1.0 / self._wall_period:.1f}), late steps {self.late_steps}, "
                f"timeout steps {self.timeout_steps}, dropped commands {self.dropped_commands}"
            )
