"""Fault injection, process faults: kills and restarts of separate node processes, lost commands.

The nodes under test run as their own processes (started like ``ros2 run``, killed with SIGKILL
like a crash); an observer node in the test process watches the topics. Counts of cycles are
asserted, never durations. The lossy-command test runs the nodes in this process (lockstep,
deterministic) with a relay that drops a seeded fraction of the commands on a best-effort link.
"""

from __future__ import annotations

import math
import random
import threading
from pathlib import Path

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from impact_bringup.client import SuiteClient, SuiteError
from impact_common.processes import NodeProcess
from impact_common.testing import wait_for
from impact_control.controller_node import ImpactControllerNode
from impact_interfaces.msg import ContactState, ImpactControllerState
from impact_interfaces.srv import PlanImpact
from impact_sim.simulator_node import SimulatorNode

TIMEOUT = 60.0
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
PICK_UP_CYCLES = 100  # states between the restarted controller's first command and its torque


def stamp_ns(msg: object) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


class Observer(Node):
    def __init__(self, context) -> None:
        super().__init__("fault_process_observer", context=context)
        self.lock = threading.Lock()
        self.states: list[JointState] = []
        self.commands: list[JointState] = []
        self.contacts: list[ContactState] = []
        self.controller: list[ImpactControllerState] = []
        for msg_type, topic, target in (
            (JointState, "/joint_states", self.states),
            (JointState, "/joint_commands", self.commands),
            (ContactState, "/impact_sim/contact", self.contacts),
            (ImpactControllerState, "/impact_controller/state", self.controller),
        ):
            self.create_subscription(msg_type, topic, self._keep(target), QOS)

    def _keep(self, target: list):
        def keep(msg: object) -> None:
            with self.lock:
                target.append(msg)

        return keep

    def count(self, target: list) -> int:
        with self.lock:
            return len(target)

    def last_contact(self) -> ContactState:
        with self.lock:
            return self.contacts[-1] if self.contacts else ContactState()

    def copy(self, target: list) -> list:
        with self.lock:
            return list(target)


@pytest.fixture
def observer(ros_context, spinner_factory) -> Observer:
    node = Observer(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    spinner_factory(executor)
    return node


def controller_process(tmp_path: Path, name: str, *args: str) -> NodeProcess:
    return NodeProcess(
        "impact_control",
        "impact_controller",
        list(args),
        log_path=tmp_path / f"{name}.log",
    )


def sim_process(tmp_path: Path, name: str) -> NodeProcess:
    # a soft wall: the impact lasts long enough to kill the controller in the middle of it
    return NodeProcess(
        "impact_sim",
        "simulator",
        ["-p", "mode:=realtime", "-p", "wall_stiffness:=100.0", "-p", "approach_speed:=0.1"],
        log_path=tmp_path / f"{name}.log",
    )


def test_planner_killed_clients_time_out_cleanly(ros_context, spinner_factory, tmp_path) -> None:
    client = SuiteClient(context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(client)
    spinner_factory(executor)
    request = PlanImpact.Request()
    request.contact_point.x, request.contact_point.y = 1.5, 0.5
    request.wall_normal.x = -1.0
    planner = NodeProcess("impact_planner", "impact_planner", log_path=tmp_path / "p1.log")
    with planner:
        assert client.plan_client.wait_for_service(timeout_sec=TIMEOUT)
        good = client.plan(request, timeout=TIMEOUT)
        planner.kill()
        with pytest.raises(SuiteError, match="no answer within"):
            client.plan(request, timeout=1.0)
    assert good.success
    client.destroy_node()


class LossyRelay(Node):
    """Forwards the controller's commands to the simulator over best effort, dropping some."""

    def __init__(self, context, fraction: float, seed: int = 8) -> None:
        super().__init__("fault_lossy_relay", context=context)
        self.random = random.Random(seed)
        self.fraction = fraction
        self.forwarded = 0
        self.dropped = 0
        best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.pub = self.create_publisher(JointState, "/joint_commands", best_effort)
        self.create_subscription(JointState, "/lossy/joint_commands", self._relay, QOS)

    def _relay(self, msg: JointState) -> None:
        if self.random.random() < self.fraction:
            self.dropped += 1
            return
        self.forwarded += 1
        self.pub.publish(msg)


def test_best_effort_command_loss_keeps_the_loop_stable(ros_context, spinner_factory, observer):
    sim = SimulatorNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("mode", value="lockstep"),
            Parameter("lockstep_timeout", value=0.02),
        ],
    )
    controller = ImpactControllerNode(
        context=ros_context,
        parameter_overrides=[Parameter("h1", value=2.0)],
        cli_args=["--ros-args", "-r", "/joint_commands:=/lossy/joint_commands"],
    )
    relay = LossyRelay(ros_context, fraction=0.2)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, controller, relay):
        executor.add_node(node)
    spinner_factory(executor)
    assert wait_for(lambda: sim.stepper.steps >= 400, TIMEOUT * 2), sim.stepper.steps
    contacts = observer.copy(observer.contacts)
    assert relay.dropped > 20 and relay.forwarded > 100
    # every lost command shows as a zero-torque (timeout) step; late answers add to it
    assert sim.timeout_steps >= relay.dropped - 2, (sim.timeout_steps, relay.dropped)
    assert contacts[-1].timeout_steps == sim.timeout_steps or contacts[-1].timeout_steps > 0
    assert not sim.stepper.diverged and all(
        finite((c.penetration, c.normal_force)) for c in contacts
    )
    undamped_peak = 0.1 * math.sqrt(4.465 / 1e5)  # v0 sqrt(m_eff / K_e) at the paper's pose
    assert max(c.penetration for c in contacts) < undamped_peak, (
        "loss made the loop worse than none"
    )
    print(
        f"\n20 % command loss: {relay.dropped} dropped, {relay.forwarded} forwarded, simulator "
        f"timeout steps {sim.timeout_steps}, peak penetration "
        f"{max(c.penetration for c in contacts) * 1e3:.3f} mm (undamped {undamped_peak * 1e3:.3f})"
    )
    for node in (sim, controller, relay):
        executor.remove_node(node)
