"""The installed `simulator` executable as its own process, read over DDS from the test process."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest
from ament_index_python.packages import get_package_share_directory
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from impact_common.processes import NodeProcess
from impact_common.spin import EXIT_BAD_PARAMETERS
from impact_common.testing import Spinner, wait_for
from impact_interfaces.msg import ContactState

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

PARAMS_FILE = Path(get_package_share_directory("impact_sim"), "config", "simulator.yaml")
TIMEOUT = 60.0


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_executable_publishes_1khz_sim_time(ros_context, tmp_path: Path) -> None:
    node = Node("simulator_reader", context=ros_context)
    lock = threading.Lock()
    clocks: list[int] = []
    states: list[JointState] = []
    contacts: list[ContactState] = []
    qos = QoSProfile(depth=1000)

    def on_clock(msg: Clock) -> None:
        with lock:
            clocks.append(_ns(msg.clock))

    def on_state(msg: JointState) -> None:
        with lock:
            states.append(msg)

    def on_contact(msg: ContactState) -> None:
        with lock:
            contacts.append(msg)

    node.create_subscription(Clock, "/clock", on_clock, qos)
    node.create_subscription(JointState, "/joint_states", on_state, qos)
    node.create_subscription(ContactState, "/impact_sim/contact", on_contact, qos)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    process = NodeProcess(
        "impact_sim",
        "simulator",
        ["--params-file", str(PARAMS_FILE), "-p", "mode:=realtime"],
        log_path=tmp_path / "simulator.log",
    )
    try:
        with Spinner(executor), process:
            assert wait_for(lambda: len(clocks) >= 300, TIMEOUT), tmp_path / "simulator.log"
            assert process.running()
        assert process.process.returncode == 0  # SIGINT is a clean stop
    finally:
        node.destroy_node()
    with lock:
        ticks = np.array(clocks)
        stamps = np.array([_ns(s.header.stamp) for s in states])
    assert np.all(ticks % 1_000_000 == 0), "sim time advances in 1 ms steps"
    assert ticks.min() < 5_000_000_000  # sim time, started at 0 (not wall time)
    diffs = np.diff(ticks)
    assert np.all(diffs > 0), "clock never goes back"
    assert np.mean(diffs == 1_000_000) > 0.9  # one tick per 1 ms step (a rare loss allowed)
    assert len(stamps) > 100
    assert states[0].name == ["joint1", "joint2", "joint3"]
    assert all(np.all(np.isfinite(s.position)) for s in states)
    # the params file's wall; the paper's start hits it at once, so by now the arm has rebounded
    assert contacts and all(c.wall_stiffness == 1e5 and not c.diverged for c in contacts)
    assert all(c.normal_velocity < 0 for c in contacts[-10:])


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("wall_stiffness:=-1.0", "wall_stiffness"),
        ("mode:=fast", "mode"),
        ("substep:=0.0003", "whole multiple"),
    ],
)
def test_executable_refuses_bad_parameters(tmp_path: Path, override: str, match: str) -> None:
    log = tmp_path / "simulator.log"
    process = NodeProcess(
        "impact_sim",
        "simulator",
        ["--params-file", str(PARAMS_FILE), "-p", override],
        log_path=log,
    ).start()
    try:
        code = process.process.wait(timeout=TIMEOUT)
    finally:
        process.stop()
    assert code == EXIT_BAD_PARAMETERS
    assert match in log.read_text()
