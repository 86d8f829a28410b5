"""Fixtures shared by every test: an isolated DDS domain, rclpy contexts, spinning helpers.

Each pytest session picks its own ROS_DOMAIN_ID (unless one is set) and keeps discovery on
localhost, so parallel runs on one machine never see each other's nodes.
"""

from __future__ import annotations

import contextlib
import os
import random
from collections.abc import Callable, Iterator

import pytest

os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random().randint(1, 100)))

# Property tests draw the same examples on every run (CI included): a failure repeats.
# HYPOTHESIS_PROFILE=random draws afresh (with the example database off as well).
try:
    from hypothesis import settings as _hypothesis_settings

    _hypothesis_settings.register_profile("derandomized", derandomize=True, database=None)
    _hypothesis_settings.register_profile("random", database=None)
    _hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "derandomized"))
except ImportError:  # hypothesis is in the lock; a bare environment still collects
    pass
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


@contextlib.contextmanager
def _lockstep_rig(make_probe: Callable[[object], object]) -> Iterator[tuple]:
    """Simulator (lockstep) + controller (always on) + a test's probe node in one executor.

    Yields (controller, simulator, probe, executor) with the executor (the nodes' own
    :class:`~impact_common.hot_loop.HotLoop`) spinning in a background thread and the probe's
    reset client matched; everything is torn down on exit.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from impact_common.hot_loop import HotLoop
    from impact_common.testing import Spinner, wait_for
    from impact_control.controller_node import ImpactControllerNode
    from impact_sim.simulator_node import SimulatorNode

    context = Context()
    rclpy.init(context=context)
    nodes: list = []
    executor = None
    try:
        controller = ImpactControllerNode(
            context=context, parameter_overrides=[Parameter("activation", value="always")]
        )
        sim = SimulatorNode(
            context=context,
            parameter_overrides=[
                Parameter("mode", value="lockstep"),
                # runs on (the tests watch an uninterrupted loop); paused otherwise
                Parameter("start_run_duration", value=1e4),
                Parameter("lockstep_timeout", value=0.5),
            ],
        )
        probe = make_probe(context)
        nodes = [controller, sim, probe]
        executor = HotLoop(context=context)
        for node in nodes:
            executor.add_node(node)
        with Spinner(executor):
            assert wait_for(probe.reset_client.service_is_ready, 20.0), "reset never matched"
            yield controller, sim, probe, executor
    finally:
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.fixture(scope="session")
def lockstep_rig() -> Callable[[Callable[[object], object]], contextlib.AbstractContextManager]:
    """Factory of in-process lockstep loops (see :func:`_lockstep_rig`)."""
    return _lockstep_rig
