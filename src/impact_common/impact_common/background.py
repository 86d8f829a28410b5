"""Spin an executor in a background thread, poll a condition: for jobs, tools and tests."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class Spinner:
    """Spins an executor in a background thread (short ``spin_once`` calls) until stopped."""

    def __init__(self, executor: object) -> None:
        self.executor = executor
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.errors: list[BaseException] = []

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception as exc:  # surfaced by stop()
                self.errors.append(exc)
                return

    def __enter__(self) -> Spinner:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        if self.errors:
            raise self.errors[0]

    def __exit__(self, *exc: object) -> None:
        self.stop()


def wait_for(predicate: Callable[[], bool], timeout: float = 10.0, period: float = 0.01) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` [s] passes; return its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period)
    return bool(predicate())
