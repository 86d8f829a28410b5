"""The node's edge: no exception raised while handling one callback ends the process.

rclpy's executors re-raise an exception of a subscription, service, timer or parameter callback
from ``spin()``, which ends the node's process. Every callback of the suite's nodes is
registered through a :class:`CallbackGuard`, which catches the exception, counts it, logs a
rate-limited warning with it and gives that cycle's safe answer:

- a subscription: the node's ``on_error(msg, reason)`` (the controller publishes zero torque
  for that state, the simulator drops the command), both counted by the node;
- a service: ``success = false`` and a message starting with :data:`INTERNAL_ERROR`;
- a timer or a parameter callback: nothing more than the log and the count.

Every guarded callback also runs under the guard's :attr:`CallbackGuard.lock`: a node's
callbacks never run at once, whether a SingleThreadedExecutor, a MultiThreadedExecutor of any
thread count or the node's own hot-path thread (:mod:`.hot_path`) calls them — one node-wide
mutually exclusive group that does not depend on the executor honouring callback groups.

Input that the node refuses by design (implausible values, wrong names) is refused before the
maths with its own reason; what reaches the guard is a bug, so its answers say "internal
error" and the fault tests fail on them.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

#: Seconds between two warnings with the same key.
WARN_PERIOD = 2.0
#: Prefix of every answer the guard gives in place of a failed service callback.
INTERNAL_ERROR = "internal error"


class _Logger(Protocol):
    def warning(self, message: str) -> Any: ...


class RateLimitedLog:
    """Warnings that repeat at most once per ``period`` [s] for each key.

    Args:
        logger: an rclpy logger (``node.get_logger()``).
        period: least time between two warnings with the same key [s].
    """

    def __init__(self, logger: _Logger, period: float = WARN_PERIOD) -> None:
        self.logger = logger
        self.period = float(period)
        self._last: dict[str, float] = {}

    def warn(self, key: str, text: str) -> bool:
        """Log ``text`` unless a warning with ``key`` was logged within the period."""
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) < self.period:
            return False
        self._last[key] = now
        self.logger.warning(text)
        return True


class CallbackGuard:
    """Wraps a node's callbacks so that an exception handles that one call safely.

    Attributes:
        errors: exceptions caught so far, by callback name.
        last_error: "<callback>: <ExceptionType>: <text>" of the newest one ("" if none).
        lock: held while any guarded callback of the node runs (re-entrant).
    """

    def __init__(self, logger: _Logger, period: float = WARN_PERIOD) -> None:
        self.lock = threading.RLock()
        self.log = RateLimitedLog(logger, period)
        self.errors: dict[str, int] = {}
        self.last_error = ""

    @property
    def total(self) -> int:
        """All exceptions caught so far."""
        return sum(self.errors.values())

    def caught(self, name: str, exc: BaseException) -> str:
        """Count and log ``exc`` raised in callback ``name``; return the reason text."""
        self.errors[name] = self.errors.get(name, 0) + 1
        reason = f"{name}: {type(exc).__name__}: {exc}"
        self.last_error = reason
        self.log.warn(
            f"exception:{name}",
            f"{INTERNAL_ERROR} in the {name} callback, handled ({self.errors[name]} so far); "
            f"the node keeps running: {exc!r}",
        )
        return reason

    def message(
        self,
        name: str,
        callback: Callable[[Any], None],
        on_error: Callable[[Any, str], None] | None = None,
    ) -> Callable[[Any], None]:
        """A subscription callback; ``on_error(msg, reason)`` gives the safe answer."""

        lock = self.lock

        def guarded(msg: Any) -> None:
            with lock:
                try:
                    callback(msg)
                except Exception as exc:
                    reason = self.caught(name, exc)
                    if on_error is not None:
                        try:
                            on_error(msg, reason)
                        except Exception as inner:
                            self.caught(f"{name} (safe answer)", inner)

        guarded.__wrapped__ = callback  # type: ignore[attr-defined]
        return guarded

    def service(self, name: str, callback: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
        """A service callback; on an exception the response says ``success = false`` and why.

        The response type must have ``success`` and ``message`` fields.
        """

        lock = self.lock

        def guarded(request: Any, response: Any) -> Any:
            with lock:
                try:
                    return callback(request, response)
                except Exception as exc:
                    reason = self.caught(name, exc)
                    response.success = False
                    response.message = f"{INTERNAL_ERROR}: {reason}"
                    return response

        guarded.__wrapped__ = callback  # type: ignore[attr-defined]
        return guarded

    def call(self, name: str, callback: Callable[..., Any]) -> Callable[..., Any]:
        """A timer or post-set parameter callback: an exception is counted and logged."""

        lock = self.lock

        def guarded(*args: Any) -> None:
            with lock:
                try:
                    callback(*args)
                except Exception as exc:
                    self.caught(name, exc)

        guarded.__wrapped__ = callback  # type: ignore[attr-defined]
        return guarded
