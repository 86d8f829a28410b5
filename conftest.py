"""Fixtures shared by every test: an isolated DDS domain, rclpy contexts, spinning helpers.

Each pytest session picks its own ROS_DOMAIN_ID (unless one is set) and keeps discovery on
localhost, so parallel runs on one machine never see each other's nodes.
"""

from __future__ import annotations

import os
import random
import threading
import time
from typing import Callable, Iterator

import pytest

os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random().randint(1, 100)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.fixture
def ros_context() -> Iterator[object]:
    """A private, initialised rclpy Context, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


class Spinner:
    """Spins an executor in a background thread (``spin_once`` with a short timeout) until stopped."""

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


@pytest.fixture
def spinner_factory() -> Iterator[Callable[[object], Spinner]]:
    """Make Spinners that are stopped after the test."""
    made: list[Spinner] = []

    def make(executor: object) -> Spinner:
        spinner = Spinner(executor).__enter__()
        made.append(spinner)
        return spinner

    yield make
    for spinner in made:
        spinner.stop()
