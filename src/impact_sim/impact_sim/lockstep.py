"""Lockstep in one process: an executor that serves the loop's messages without a wait set.

With the simulator and controller nodes in one process, each lockstep step is two hand-overs
(state → controller, command → simulator), both delivered inside the publishing call by Fast
DDS's intra-process path. rclpy's :class:`~rclpy.executors.SingleThreadedExecutor` rebuilds and
waits on a wait set of every entity of both nodes (subscriptions, timers, about a dozen
parameter and reset services, guard conditions) for each hand-over, which costs more than the
step itself. :class:`HotPathExecutor` first takes a waiting message from the loop's own
subscriptions and runs its callback directly; only when none is waiting, or at least every
``full_spin_period``, does it spin once the ordinary way, so services, timers (the lockstep
timeout) and other subscriptions keep being served.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from rclpy.executors import SingleThreadedExecutor
from rclpy.subscription import Subscription

#: Longest wall time [s] the hot path runs before one ordinary spin serves everything else.
FULL_SPIN_PERIOD = 0.005


class HotPathExecutor(SingleThreadedExecutor):
    """A SingleThreadedExecutor that serves ``hot`` subscriptions first, without a wait set.

    Args:
        hot: subscriptions (of nodes added to this executor) whose waiting messages are taken
            and handled directly, in this order of priority.
        full_spin_period: at least this often [s] an ordinary spin runs instead, so services
            and timers are served while the hot path is busy.
        context: forwarded to :class:`~rclpy.executors.SingleThreadedExecutor`.
    """

    def __init__(
        self,
        hot: Sequence[Subscription],
        *,
        full_spin_period: float = FULL_SPIN_PERIOD,
        context: object | None = None,
    ) -> None:
        super().__init__(context=context)
        self._hot = tuple(hot)
        self._full_spin_period = float(full_spin_period)
        self._next_full_spin = 0.0

    def _take_hot(self) -> bool:
        """Handle one waiting message of a hot subscription; False when none was waiting."""
        for sub in self._hot:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is not None:
                if sub._callback_type is Subscription.CallbackType.MessageOnly:
                    sub.callback(taken[0])
                else:
                    sub.callback(*taken)
                return True
        return False

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Handle one waiting hot message, else (or when a full spin is due) spin once [s]."""
        now = time.monotonic()
        if now < self._next_full_spin and self._take_hot():
            return
        self._next_full_spin = now + self._full_spin_period
        super().spin_once(timeout_sec)
