"""Fixtures shared by every test: an isolated DDS domain, rclpy contexts, spinning helpers.

Each pytest process (each pytest-xdist worker too) takes a free DDS domain of its own, held for
the session (:func:`impact_common.domains.lease_free_domain`, as the main job and ``impact_rig``
take theirs: a lock per domain, and none a participant on this machine already uses), and keeps
discovery on localhost, so runs on one machine — this checkout's, another's, a graph started by
hand — never see each other's nodes. A ``ROS_DOMAIN_ID`` of the caller's is not used: the
tests' graph is private (a shell's domain is often a running robot's or simulator's).
"""

from __future__ import annotations

import atexit
import contextlib
import os
from collections.abc import Callable, Iterator

import pytest

try:
    from impact_common.domains import TEST_DOMAINS, lease_free_domain

    #: This process's domain, held until it ends (its children inherit ROS_DOMAIN_ID).
    SESSION_DOMAIN = lease_free_domain(TEST_DOMAINS)
    os.environ["ROS_DOMAIN_ID"] = str(SESSION_DOMAIN.domain)
    atexit.register(SESSION_DOMAIN.release)
except ImportError:  # collected without the install space: nothing starts a graph then
    pass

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
# The suite's Fast DDS discovery profile (impact_bringup.graph.discovery_profile), as the main job
# uses it, for the test processes' participants and every process they start; a profile named
# by the caller is kept.
try:
    from impact_bringup.graph.discovery_profile import with_discovery_profile

    with_discovery_profile(os.environ)
except ImportError:  # collected without the install space: nothing starts a graph then
    pass

#: The modules that take longest in ``make test``'s parallel phase, longest first (seconds of
#: their tests on 3 workers on 2 cores, 2026-12-20: 83, 70, 62, 61, 52, 45, 42, 40, 33, 31, 28,
#: 19, 19, 18, 17, 14, 11). Collected first, in this order, so that pytest-xdist (``--dist
#: loadscope --no-loadscope-reorder``, scripts/run_tests.py) starts them first and the short
#: modules fill in around them: started last, the longest module alone was the phase's tail.
#: Only the order changes; a module not named here runs after these, in collection order.
LONGEST_FIRST = (
    "test_any_executor",
    "test_job_other_arms",
    "test_job_panda_limits",
    "test_job_other_walls",
    "test_fault_job",
    "test_study",
    "test_main_job",
    "test_planner_optimality",
    "test_any_arm",
    "test_container",
    "test_job_load",
    "test_traced_self_motion",
    "test_main_graph",
    "test_self_motion",
    "test_job_worker",
    "test_fault_params",
    "test_planner_node",
    "test_planner_process",
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The modules of :data:`LONGEST_FIRST` first, in its order (a stable sort: the tests of a
    module keep theirs)."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.stem, len(rank)))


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
    # the nodes they served, destroyed now (their spinners stopped, their context not yet
    # shut down), not left to the garbage collector: it may finalise them from any later
    # test's thread (a serial-phase run segfaulted once collecting in a spin thread)
    for spinner in made:
        for node in spinner.executor.get_nodes():
            node.destroy_node()
        spinner.executor.shutdown(timeout_sec=5.0)


def _lockstep_nodes(
    context: object, activation: str | None = "always", **sim_params: object
) -> tuple:
    """The suite's controller and its simulator in lockstep, not yet in an executor.

    ``activation`` is the controller's gate (``"always"`` by default: no gate whose history a
    later impact could depend on; ``None`` keeps the node's default, ``on_contact``);
    ``sim_params`` override the simulator's parameters (``mode`` is ``lockstep``). Returns
    ``(controller, simulator)``; the caller destroys them.
    """
    from rclpy.parameter import Parameter

    from impact_control.controller_node import ImpactControllerNode
    from impact_sim.simulator_node import SimulatorNode

    gate = [] if activation is None else [Parameter("activation", value=activation)]
    controller = ImpactControllerNode(context=context, parameter_overrides=gate)
    overrides = {"mode": "lockstep", **sim_params}
    sim = SimulatorNode(
        context=context,
        parameter_overrides=[Parameter(name, value=value) for name, value in overrides.items()],
    )
    return controller, sim


@pytest.fixture(scope="session")
def lockstep_nodes() -> Callable[..., tuple]:
    """Factory of the lockstep pair (see :func:`_lockstep_nodes`)."""
    return _lockstep_nodes


@contextlib.contextmanager
def _lockstep_rig(make_probe: Callable[[object], object]) -> Iterator[tuple]:
    """Simulator (lockstep) + controller (always on) + a test's probe node in one executor.

    Yields (controller, simulator, probe, executor) with the executor (the nodes' own
    :class:`~impact_common.hot_loop.HotLoop`) spinning in a background thread and the probe's
    reset client matched; everything is torn down on exit.
    """
    import rclpy
    from rclpy.context import Context

    from impact_common.hot_loop import HotLoop
    from impact_common.testing import Spinner, wait_for

    context = Context()
    rclpy.init(context=context)
    nodes: list = []
    executor = None
    try:
        # runs on (the tests watch an uninterrupted loop); paused otherwise
        controller, sim = _lockstep_nodes(context, start_run_duration=1e4, lockstep_timeout=0.5)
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


FOXGLOVE_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "test", "foxglove")


@pytest.fixture(scope="session")
def foxglove_read() -> Callable[..., tuple[list, dict]]:
    """Read an MCAP with Foxglove's own readers (``test/foxglove/read_mcap.mjs`` under node).

    Returns a function ``read(path, topics) -> (messages, counts)``: ``messages`` the decoded
    messages of ``topics`` as ``(topic, log_time, msg)`` with attribute access (like
    mcap_ros2's), ``counts`` the messages per topic of the whole file, every one decoded. The
    npm packages are installed once from ``test/foxglove/package-lock.json`` (``npm ci``);
    the tests that use this are skipped where node, npm or the registry are not available.
    """
    import json
    import shutil
    import subprocess
    from types import SimpleNamespace

    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node/npm not found: Foxglove's readers not checked")
    if not os.path.isdir(os.path.join(FOXGLOVE_DIR, "node_modules", "@mcap", "core")):
        proc = subprocess.run(
            [npm, "ci", "--no-audit", "--no-fund", "--prefix", FOXGLOVE_DIR],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        if proc.returncode != 0:
            pytest.skip(f"npm ci failed, Foxglove's readers not checked: {proc.stderr[-500:]}")

    def read(path: object, topics: tuple[str, ...] = ()) -> tuple[list, dict]:
        proc = subprocess.run(
            [node, os.path.join(FOXGLOVE_DIR, "read_mcap.mjs"), str(path), ",".join(topics)],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        lines = proc.stdout.splitlines()
        assert proc.returncode == 0 and lines, proc.stderr[-3000:] + proc.stdout[-3000:]
        summary = json.loads(lines[-1])
        assert summary["errors"] == []
        messages = []
        for line in lines[:-1]:
            row = json.loads(line, object_hook=lambda d: SimpleNamespace(**d))
            messages.append((row.topic, row.log_time, row.msg))
        return messages, summary["counts"]

    return read


# --- the tests that run the main job ------------------------------------------------------


@pytest.fixture(scope="session")
def job_command() -> Callable[..., list[str]]:
    """``command(output, *options)``: the main job's command line (``make run``'s code path),
    writing its run folder under ``output``."""
    import sys

    def command(output: object, *options: str) -> list[str]:
        return [sys.executable, "-m", "impact_bringup.job", "--output", str(output), *options]

    return command


@pytest.fixture
def reduced_arm_job(tmp_path, job_command) -> Callable[..., object]:
    """``run(robot, domain_offset, *options)``: another arm's main job, reduced (2 sweep
    points, 60 ms windows unless ``options`` say otherwise), on a domain of its own; its run
    folder (a :class:`pathlib.Path`)."""
    import subprocess

    from impact_common.testing import domain_env

    def run(robot: str, domain_offset: int, *options: str) -> object:
        proc = subprocess.run(
            job_command(tmp_path, "--robot", robot, "--sweep-points", "2", "--duration", "0.06",
                        *options),
            capture_output=True, text=True, timeout=600, env=domain_env(domain_offset),
        )  # fmt: skip
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        (run_dir,) = list(tmp_path.iterdir())
        return run_dir

    return run


@pytest.fixture(scope="session")
def read_mcap() -> Callable[[object], tuple[list, dict]]:
    """``read(path) -> (messages, metadata)``: a recording decoded by mcap_ros2's decoder;
    ``messages`` as ``(topic, log time [ns], msg)`` in log-time order, ``metadata`` by record
    name."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    def read(path: object) -> tuple[list, dict]:
        with open(path, "rb") as handle:
            reader = make_reader(handle, decoder_factories=[DecoderFactory()])
            messages = [
                (channel.topic, message.log_time, msg)
                for _s, channel, message, msg in reader.iter_decoded_messages()
            ]
            metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        return messages, metadata

    return read


@pytest.fixture(scope="session")
def tf_oracle() -> Callable[[list, str], tuple[int, float]]:
    """``check(messages, robot) -> (checked /tf messages, worst distance [m])``: every recorded
    /tf, composed with the /tf_static before it by a tf consumer of our own, puts the robot's
    tip frame on the tip of the /impact_sim/contact of the same stamp (< 1e-9 m); the frame
    pairs are the URDF's joints (fixed ones on /tf_static, every moving one on /tf).

    ``messages``: (topic, log time [ns], msg) in log-time order, from either decoder.
    """
    import xml.etree.ElementTree as ET

    import numpy as np

    from impact_common.tf_consumer import TfTree
    from impact_dynamics.model.robots import load_robot

    def ns(stamp: object) -> int:
        return stamp.sec * 1_000_000_000 + stamp.nanosec

    def check(messages: list, robot: str) -> tuple[int, float]:
        arm = load_robot(robot).arm
        tip_frame = arm.model.frames[arm.tip_frame_id].name
        joints = {(j.find("parent").get("link"), j.find("child").get("link")): j.get("type")
                  for j in ET.parse(arm.urdf_path).getroot().iter("joint")}  # fmt: skip
        fixed = {pair for pair, kind in joints.items() if kind == "fixed"}
        contact = {t: m for topic, t, m in messages if topic == "/impact_sim/contact"}
        tree, checked, worst, statics = TfTree(), 0, 0.0, 0
        for topic, t, m in messages:
            if topic == "/tf_static":
                assert {(x.header.frame_id, x.child_frame_id) for x in m.transforms} == fixed
                tree.add(m.transforms)
                statics += 1
            elif topic == "/tf":
                assert statics, "a /tf before any /tf_static"
                pairs = {(x.header.frame_id, x.child_frame_id) for x in m.transforms}
                assert pairs == set(joints) - fixed and len(m.transforms) == arm.n
                assert all(ns(x.header.stamp) == t for x in m.transforms)
                tree.add(m.transforms)
                _R, tip = tree.pose(tip_frame)
                c = contact[t]
                world = np.zeros(3)
                world[list(arm.task_axes)] = (c.tip.x, c.tip.y, c.tip.z)[: arm.m]
                distance = float(np.linalg.norm(tip - world))
                assert distance < 1e-9, (robot, t, distance)
                worst = max(worst, distance)
                checked += 1
        assert checked > 0 and statics > 0
        return checked, worst

    return check
