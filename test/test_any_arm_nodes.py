"""The three nodes with another arm (issue 16): ``robot:=panda`` and ``robot:=planar_4r``.

Launch-free, real nodes over DDS in a private context: /plan_impact for the Panda's table
(the issue's Done-when case), the controller's ros2_control command format and 3-D contact
normal, the simulator's 3-D plane wall, and a closed-loop Panda impact in lockstep.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from impact_common.params import ParameterConfigError
from impact_common.testing import RecordingNode, Spinner, wait_for
from impact_control.controller_node import ImpactControllerNode
from impact_dynamics.model.robots import ROBOTS, load_robot
from impact_dynamics.planning.planner_choice import impact_planner
from impact_interfaces.msg import ContactState, ImpactControllerState
from impact_interfaces.srv import PlanImpact, ResetSimulation
from impact_planner.planner_node import SERVICE_NAME, ImpactPlannerNode
from impact_sim.contact import Wall
from impact_sim.simulator_node import SimulatorNode
from impact_sim.stepper import Stepper

TIMEOUT = 60.0
PANDA = ROBOTS["panda"]
TABLE_POINT = (0.5, 0.0, 0.2)
TABLE_NORMAL = (0.0, 0.0, 1.0)
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _ns(stamp: object) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def plan_request(point, normal, criterion: str = "") -> PlanImpact.Request:
    request = PlanImpact.Request()
    request.contact_point.x, request.contact_point.y, request.contact_point.z = map(float, point)
    request.wall_normal.x, request.wall_normal.y, request.wall_normal.z = map(float, normal)
    request.criterion = criterion
    return request


@pytest.fixture
def planner_client(ros_context, spinner_factory):
    """Make a planner node for a robot and return a function calling its /plan_impact."""
    made: list[Node] = []
    spinners: list = []

    def make(robot: str):
        node = ImpactPlannerNode(
            context=ros_context, parameter_overrides=[Parameter("robot", value=robot)]
        )
        client_node = Node(f"any_arm_client_{len(made)}", context=ros_context)
        made.extend((node, client_node))
        executor = SingleThreadedExecutor(context=ros_context)
        executor.add_node(node)
        executor.add_node(client_node)
        spinners.append(spinner_factory(executor))
        client = client_node.create_client(PlanImpact, SERVICE_NAME)
        assert wait_for(client.service_is_ready, TIMEOUT)

        def call(request: PlanImpact.Request) -> PlanImpact.Response:
            future = client.call_async(request)
            assert wait_for(future.done, TIMEOUT), "no answer"
            return future.result()

        return node, call

    yield make
    for spinner in spinners:  # stopped before its nodes go (a node destroyed mid-spin races)
        spinner.stop()
    for node in made:
        node.destroy_node()


# --- planner ---------------------------------------------------------------------------------
def test_plan_impact_for_the_panda_table(planner_client) -> None:
    """Done when: robot:=panda, normal (0, 0, 1), point (0.5, 0, 0.2) → a 7-joint configuration
    whose tip is on the point within 1 mm, inside the joint limits, with a_x and the predicted
    penetration."""
    _, call = planner_client("panda")
    response = call(plan_request(TABLE_POINT, TABLE_NORMAL))
    assert response.success, response.message
    arm = load_robot("panda").arm  # Pinocchio's forward kinematics, not the planner's chain
    q = np.asarray(response.configuration.position)
    assert list(response.configuration.name) == list(arm.joint_names)
    assert q.shape == (7,)
    assert np.linalg.norm(arm.tip_position(q) - TABLE_POINT) <= 1e-3
    assert arm.within_limits(q)
    assert response.a_x > 0 and math.isfinite(response.a_x)
    assert response.predicted_peak_penetration > 0
    assert response.predicted_peak_force == pytest.approx(1e5 * response.predicted_peak_penetration)
    assert response.local_optima >= 1
    assert "distinct local optima" in response.message
    # the approach is net motion along −n at the default 0.1 m/s
    dq = np.asarray(response.configuration.velocity)
    np.testing.assert_allclose(arm.jacobian(q) @ dq, (0.0, 0.0, -0.1), atol=1e-9)


def test_plan_impact_for_the_planar_4r_and_bad_requests(planner_client) -> None:
    node, call = planner_client("planar_4r")
    response = call(plan_request((1.6, 0.0, 0.0), (-1.0, 0.0, 0.0), "peak_penetration"))
    assert response.success, response.message
    arm = load_robot("planar_4r").arm
    q = np.asarray(response.configuration.position)
    assert q.shape == (4,)
    np.testing.assert_allclose(arm.tip_position(q), (1.6, 0.0), atol=1e-9)
    refused = call(plan_request((1.6, 0.0, 0.3), (-1.0, 0.0, 0.0)))
    assert not refused.success and "x-y plane" in refused.message
    far = call(plan_request((9.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    assert not far.success and "unreachable" in far.message
    # kd has the arm's four values; three are refused with the reason
    result = node.set_parameters([Parameter("kd", value=[1.0, 2.0, 3.0])])[0]
    assert not result.successful and "4 values" in result.reason


def test_unknown_robot_is_refused_at_start(ros_context) -> None:
    with pytest.raises(ParameterConfigError, match="robot"):
        ImpactPlannerNode(
            context=ros_context, parameter_overrides=[Parameter("robot", value="ur5")]
        )


# --- controller: ros2_control command format, 3-D normal -------------------------------------
class Listener(RecordingNode):
    def __init__(self, **kwargs: object) -> None:
        super().__init__("any_arm_listener", **kwargs)
        self.commands: list[Float64MultiArray] = self.record(
            Float64MultiArray, "/effort_controller/commands", RELIABLE
        )
        self.states: list[ImpactControllerState] = self.record(
            ImpactControllerState, "/impact_controller/state", RELIABLE
        )
        self.state_pub = self.create_publisher(JointState, "/joint_states", RELIABLE)
        self.wrench_pub = self.create_publisher(WrenchStamped, "/ft_sensor/wrench", RELIABLE)


def test_controller_drives_a_forward_effort_controller(ros_context, spinner_factory) -> None:
    controller = ImpactControllerNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("robot", value="panda"),
            Parameter("activation", value="always"),
            Parameter("command_format", value="float64_multi_array"),
            Parameter("command_topic", value="/effort_controller/commands"),
            Parameter("wrench_topic", value="/ft_sensor/wrench"),
        ],
    )
    listener = Listener(context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(controller)
    executor.add_node(listener)
    spinner_factory(executor)
    try:
        assert controller.law.kd == PANDA.kd
        assert controller.normal == (0.0, 0.0, 1.0)  # the robot's default wall: the table
        assert wait_for(lambda: listener.state_pub.get_subscription_count() > 0, TIMEOUT)
        assert wait_for(lambda: listener.wrench_pub.get_subscription_count() > 0, TIMEOUT)
        wrench = WrenchStamped()
        wrench.wrench.force.x, wrench.wrench.force.z = 30.0, 40.0  # a 50 N push, 3-D
        state = JointState()
        state.name = [f"panda_joint{i}" for i in range(1, 8)]
        state.position = list(PANDA.nominal_q)
        state.velocity = [0.1, -0.2, 0.05, 0.1, 0.3, -0.1, 0.2]

        def answered() -> bool:
            listener.wrench_pub.publish(wrench)
            listener.state_pub.publish(state)
            with listener.lock:
                return bool(listener.commands) and any(s.in_contact for s in listener.states)

        assert wait_for(answered, TIMEOUT, period=0.05)
        with listener.lock:
            command = listener.commands[-1]
            last = next(s for s in reversed(listener.states) if s.in_contact)
        tau = np.asarray(command.data)
        assert tau.shape == (7,) and np.all(np.isfinite(tau)) and np.any(tau != 0.0)
        assert np.all(np.abs(tau) <= load_robot("panda").arm.effort_limits)
        normal = (last.contact_normal.x, last.contact_normal.y, last.contact_normal.z)
        np.testing.assert_allclose(normal, (0.6, 0.0, 0.8), atol=1e-12)
        assert last.a_x > 0 and last.effective_mass > 0
        np.testing.assert_allclose(last.tau_command, tau)
    finally:
        controller.destroy_node()
        listener.destroy_node()


# --- the closed loop: simulator and controller, Panda, lockstep -------------------------------
class Probe(RecordingNode):
    def __init__(self, **kwargs: object) -> None:
        super().__init__("any_arm_probe", **kwargs)
        self.contacts: list[ContactState] = self.record(
            ContactState, "/impact_sim/contact", RELIABLE
        )
        self.joints: list[JointState] = self.record(JointState, "/joint_states", RELIABLE)
        self.reset_client = self.create_client(ResetSimulation, "/impact_sim/reset")

    def run(self, q: np.ndarray, run_time: float, *, speed: float = 0.1, wall=None) -> tuple:
        """Reset at q (net-only approach), wait ``run_time`` of sim time; return the joint
        states and contact states since the reset."""
        self.clear()
        request = ResetSimulation.Request()
        request.state.name = [f"panda_joint{i}" for i in range(1, 8)]
        request.state.position = [float(v) for v in q]
        request.approach_speed = speed
        request.run_duration = run_time
        if wall is not None:
            request.move_wall = True
            point, normal = wall
            request.wall_point.x, request.wall_point.y, request.wall_point.z = point
            request.wall_normal.x, request.wall_normal.y, request.wall_normal.z = normal
        future = self.reset_client.call_async(request)
        assert wait_for(future.done, TIMEOUT), "reset did not answer"
        assert future.result().success, future.result().message
        start = _ns(future.result().header.stamp)
        end = start + round(run_time * 1e9)

        def advanced() -> bool:
            with self.lock:
                return any(_ns(c.header.stamp) >= end for c in self.contacts)

        assert wait_for(advanced, TIMEOUT), "the loop did not advance"
        with self.lock:
            joints = [j for j in self.joints if start <= _ns(j.header.stamp) <= end]
            contacts = [c for c in self.contacts if start <= _ns(c.header.stamp) <= end]
        return joints, contacts


def _panda_rig(context, gravity=(0.0, 0.0, 0.0)):
    arm_params = [Parameter("robot", value="panda"), Parameter("gravity", value=list(gravity))]
    controller = ImpactControllerNode(
        context=context, parameter_overrides=[*arm_params, Parameter("activation", value="always")]
    )
    sim = SimulatorNode(
        context=context,
        parameter_overrides=[
            *arm_params,
            Parameter("mode", value="lockstep"),
            Parameter("start_run_duration", value=0.01),  # the loop closes, then pauses
            # long: a step taken without the controller's command (a timeout) is what the test
            # rules out, and a loaded machine can delay one answer by more than 0.5 s
            Parameter("lockstep_timeout", value=5.0),
            Parameter("command_reliability", value="reliable"),
        ],
    )
    probe = Probe(context=context)
    return controller, sim, probe


@pytest.fixture
def panda_loop(ros_context) -> Iterator[tuple]:
    nodes = _panda_rig(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in nodes:
        executor.add_node(node)
    with Spinner(executor):
        assert wait_for(nodes[2].reset_client.service_is_ready, TIMEOUT)
        assert wait_for(lambda: nodes[0].commands_sent > 5, TIMEOUT), "loop did not close"
        yield nodes
    for node in nodes:
        node.destroy_node()


def test_panda_impact_in_lockstep(panda_loop) -> None:
    """The planner's configuration hits the table; impact control gives finite torques within
    the limits and less penetration than no damping (h1 = h2 = 0)."""
    controller, sim, probe = panda_loop
    loaded = load_robot("panda")
    plan = impact_planner(loaded.arm, np.asarray(PANDA.kd)).plan(TABLE_POINT, TABLE_NORMAL)
    peaks = {}
    for h1 in (0.0, 1.0):
        controller.set_parameters([Parameter("h1", value=h1), Parameter("h2", value=h1)])
        joints, contacts = probe.run(plan.q, 0.04)
        assert len(contacts) >= 35 and not any(c.diverged for c in contacts)
        efforts = np.array([j.effort for j in joints])
        assert efforts.shape[1] == 7 and np.all(np.isfinite(efforts))
        assert np.all(np.abs(efforts) <= loaded.arm.effort_limits)
        pen = np.array([c.penetration for c in contacts])
        assert np.all(np.isfinite(pen)) and pen.max() > 0
        # the tip is on the table's plane: ContactState carries z
        first = contacts[0]
        assert first.wall_normal.z == pytest.approx(1.0)
        assert first.tip.z == pytest.approx(0.2, abs=1e-9)
        peaks[h1] = float(pen.max())
        if h1 > 0:
            assert np.any(efforts != 0.0)
    # undamped: v0 sqrt(m/K_e) with the frictionless-wall mass, within a few per cent
    assert peaks[0.0] == pytest.approx(0.1 * math.sqrt(plan.effective_mass / 1e5), rel=0.05)
    assert peaks[1.0] < 0.8 * peaks[0.0], peaks
    assert sim.timeout_steps == 0


def test_panda_reset_moves_the_wall_to_any_plane(panda_loop) -> None:
    _, _, probe = panda_loop
    loaded = load_robot("panda")
    # a wall facing −x at the tip of the ready pose
    q = np.asarray(PANDA.nominal_q)
    tip = loaded.arm.tip_position(q)
    normal = np.array([-1.0, 0.0, 0.5]) / np.linalg.norm([-1.0, 0.0, 0.5])
    _, contacts = probe.run(q, 0.005, wall=(tuple(tip), tuple(normal)))
    last = contacts[-1]
    np.testing.assert_allclose(
        (last.wall_normal.x, last.wall_normal.y, last.wall_normal.z), normal, atol=1e-12
    )
    assert last.penetration > 0  # moving along −n into it


def test_gravity_compensation_holds_the_panda(ros_context) -> None:
    """With gravity on in both nodes the compensated arm stays where it was put; the same arm
    without torque (the pure stepper) falls."""
    gravity = (0.0, 0.0, -9.81)
    nodes = _panda_rig(ros_context, gravity)
    controller, sim, probe = nodes
    assert sim.stepper.arm.model.gravity.linear[2] == pytest.approx(-9.81)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in nodes:
        executor.add_node(node)
    q = np.asarray(PANDA.nominal_q)
    try:
        with Spinner(executor):
            assert wait_for(probe.reset_client.service_is_ready, TIMEOUT)
            assert controller.law.gravity_compensation
            joints, _ = probe.run(q, 0.1, speed=0.0)
        held = max(float(np.max(np.abs(np.asarray(j.position) - q))) for j in joints)
        assert held < 1e-3, held
        arm = load_robot("panda", gravity=gravity).arm
        free = Stepper(arm, Wall(TABLE_POINT, TABLE_NORMAL))
        free.set_state(q, np.zeros(7))
        for _ in range(100):
            free.step(np.zeros(7))
        assert float(np.max(np.abs(free.q - q))) > 20 * held
    finally:
        for node in nodes:
            node.destroy_node()
