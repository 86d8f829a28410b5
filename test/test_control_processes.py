"""The controller as its own process closes the loop with the simulator process (realtime mode).

An observer node in the test process records every state and command; a command answers the
state with the same stamp. The numbers (commands per second, state-to-command latency at the
observer) are printed, not asserted: timing belongs to bench/bench_control.py.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from impact_common.processes import NodeProcess
from impact_common.testing import wait_for
from impact_interfaces.msg import ContactState, ImpactControllerState

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

DURATION = 2.5  # [s] wall time of the closed loop


class Observer(Node):
    """Receive times of states and commands by stamp [s, monotonic]."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("control_process_observer", **kwargs)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.lock = threading.Lock()
        self.states: dict[int, float] = {}
        self.commands: dict[int, float] = {}
        self.efforts: list[tuple[float, ...]] = []
        self.create_subscription(JointState, "/joint_states", self._on_state, qos)
        self.create_subscription(JointState, "/joint_commands", self._on_command, qos)
        self.commands_sent = 0
        self.timeout_steps = 0
        self.create_subscription(
            ImpactControllerState, "/impact_controller/state", self._on_controller, qos
        )
        self.create_subscription(ContactState, "/impact_sim/contact", self._on_contact, qos)

    def _on_controller(self, msg: ImpactControllerState) -> None:
        self.commands_sent = max(self.commands_sent, msg.commands_sent)

    def _on_contact(self, msg: ContactState) -> None:
        self.timeout_steps = max(self.timeout_steps, msg.timeout_steps)

    @staticmethod
    def _key(msg: JointState) -> int:
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def _on_state(self, msg: JointState) -> None:
        with self.lock:
            self.states[self._key(msg)] = time.monotonic()

    def _on_command(self, msg: JointState) -> None:
        with self.lock:
            self.commands[self._key(msg)] = time.monotonic()
            self.efforts.append(tuple(msg.effort))


@pytest.mark.slow
@pytest.mark.parametrize("executor_name", ["hot_loop", "single_threaded"])
def test_controller_process_closes_loop_with_simulator_process(
    ros_context, spinner_factory, tmp_path, executor_name
) -> None:
    """Both executables close the loop on the hot loop and on the fallback executor."""
    observer = Observer(context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(observer)
    spinner_factory(executor)
    choice = ["-p", f"executor:={executor_name}"]
    controller = NodeProcess(
        "impact_control", "impact_controller", choice, log_path=tmp_path / "controller.log"
    )
    sim = NodeProcess(
        "impact_sim",
        "simulator",
        ["-p", "mode:=realtime", *choice],
        log_path=tmp_path / "sim.log",
    )
    with controller:
        # the controller is up (it subscribes) before the simulator starts the impact
        assert wait_for(lambda: observer.count_subscribers("/joint_states") >= 1, 30.0), (
            tmp_path / "controller.log"
        ).read_text()
        with sim:
            # the observer's own discovery of the simulator can finish after the controller's:
            # wait until it sees both streams before measuring
            assert wait_for(
                lambda: len(observer.commands) > 10 and len(observer.states) > 10, 30.0
            ), (tmp_path / "sim.log").read_text() + (tmp_path / "controller.log").read_text()
            with observer.lock:
                observer.states.clear()
                observer.commands.clear()
            start = time.monotonic()
            sent0, timeouts0 = observer.commands_sent, observer.timeout_steps
            time.sleep(DURATION)
            sent = observer.commands_sent - sent0
            timeouts = observer.timeout_steps - timeouts0
            with observer.lock:
                states = dict(observer.states)
                commands = dict(observer.commands)
                efforts = list(observer.efforts)
            elapsed = time.monotonic() - start
            assert sim.running() and controller.running()
    assert controller.process.returncode == 0, (tmp_path / "controller.log").read_text()
    served_by = {"hot_loop": "HotLoop", "single_threaded": "SingleThreadedExecutor"}
    for log in ("controller.log", "sim.log"):
        assert f"served by {served_by[executor_name]}" in (tmp_path / log).read_text(), log
    matched = [commands[k] - states[k] for k in commands if k in states]
    # the loop is closed: commands answer states (how many is the benchmark's business)
    assert len(matched) >= 50 and sent >= 50, (len(matched), len(states), sent)
    assert all(math.isfinite(v) for e in efforts for v in e)
    latency = np.array(matched) * 1e3
    print(
        f"\ncontroller process <-> simulator process (realtime, {executor_name}), "
        f"{elapsed:.2f} s: "
        f"controller sent {sent / elapsed:.0f} commands/s, simulator zero-torque (timeout) "
        f"steps {timeouts}; observer saw {len(states) / elapsed:.0f} states/s, "
        f"{len(commands) / elapsed:.0f} commands/s, "
        f"latency at the observer p50 {np.percentile(latency, 50):.3f} ms, "
        f"p99 {np.percentile(latency, 99):.3f} ms"
    )
