"""Fixtures shared by every test: an isolated DDS domain, rclpy contexts, spinning helpers.

Each pytest session picks its own ROS_DOMAIN_ID (unless one is set) and keeps discovery on
localhost, so parallel runs on one machine never see each other's nodes.
"""

from __future__ import annotations

import os
import random
from collections.abc import Callable, Iterator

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


@pytest.fixture
def spinner_factory() -> Iterator[Callable[[object], object]]:
    """Make Spinners that are stopped after the test."""
    from impact_common.testing import Spinner

    made: list[Spinner] = []

    def make(executor: object) -> Spinner:
        spinner = Spinner(executor).__enter__()
        made.append(spinner)
        return spinner

    yield make
    for spinner in made:
        spinner.stop()
