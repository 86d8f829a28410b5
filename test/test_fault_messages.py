"""Fault injection, bad messages: every topic the simulator and the controller subscribe to.

Launch-free: the node under test and a rogue node that publishes bad input share a private
context, spun in a thread. Each bad message must be dropped and counted (never reach the maths),
every output must stay finite, and the node must answer good input afterwards. The floods run at
10x the simulator's 1 kHz; their achieved rates are printed, not asserted.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from impact_common.testing import RecordingNode, wait_for
from impact_common.testing import joint_state as make_joint_state
from impact_control.controller_node import ImpactControllerNode
from impact_interfaces.msg import ContactState, ImpactControllerState
from impact_sim.simulator_node import SimulatorNode

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

TIMEOUT = 30.0
NAMES = ["joint1", "joint2", "joint3"]
Q = np.radians([60.0, -60.0, -60.0])
DQ = np.array([0.05, -0.1, 0.2])
FLOOD_RATE = 10_000.0  # [msg/s]: 10x the simulator's 1 kHz
FLOOD_SECONDS = 1.0
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def stamp_ns(msg: object) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def joint_state(stamp: int, names=NAMES, position=Q, velocity=DQ, effort=()) -> JointState:
    """The paper arm's test state (Q, DQ) unless told otherwise."""
    return make_joint_state(stamp, names, position, velocity, effort)


def finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


class Rogue(RecordingNode):
    """Publishes on the nodes' inputs and records their outputs."""

    def __init__(self, context, publish_qos: QoSProfile = RELIABLE) -> None:
        super().__init__("fault_rogue", context=context)
        self.state_pub = self.create_publisher(JointState, "/joint_states", publish_qos)
        self.wrench_pub = self.create_publisher(WrenchStamped, "/wall/wrench", publish_qos)
        self.command_pub = self.create_publisher(JointState, "/joint_commands", publish_qos)
        self.commands: list[JointState] = self.record(JointState, "/joint_commands", RELIABLE)
        self.controller_states: list[ImpactControllerState] = self.record(
            ImpactControllerState, "/impact_controller/state", RELIABLE
        )
        self.sim_states: list[JointState] = []
        self.contacts: list[ContactState] = []

    def record_simulator(self) -> None:
        self.sim_states = self.record(JointState, "/joint_states", RELIABLE)
        self.contacts = self.record(ContactState, "/impact_sim/contact", RELIABLE)

    def answer_for(self, stamp: int, timeout: float = TIMEOUT) -> JointState | None:
        def find() -> JointState | None:
            with self.lock:
                return next((c for c in self.commands if stamp_ns(c) == stamp), None)

        wait_for(lambda: find() is not None, timeout)
        return find()

    def wrench(self, fx: float, fy: float = 0.0, fz: float = 0.0) -> WrenchStamped:
        msg = WrenchStamped()
        msg.header.frame_id = "world"
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = fx, fy, fz
        return msg


def flood(publish: Callable[[int], None], rate: float, seconds: float) -> float:
    """Call ``publish(i)`` at ``rate`` [1/s] for ``seconds``; return the achieved rate."""
    start = time.perf_counter()
    count = int(rate * seconds)
    for i in range(count):
        while time.perf_counter() < start + i / rate:
            pass
        publish(i)
    return count / (time.perf_counter() - start)


@pytest.fixture
def spin(ros_context, spinner_factory) -> Iterator[Callable[..., None]]:
    nodes: list[Node] = []

    def start(*made: Node) -> None:
        executor = SingleThreadedExecutor(context=ros_context)
        for node in made:
            executor.add_node(node)
        nodes.extend(made)
        spinner_factory(executor)

    yield start


@pytest.fixture
def controller_rig(ros_context, spin) -> tuple[ImpactControllerNode, Rogue]:
    controller = ImpactControllerNode(
        context=ros_context, parameter_overrides=[Parameter("activation", value="always")]
    )
    rogue = Rogue(ros_context)
    spin(controller, rogue)
    assert wait_for(
        lambda: (
            rogue.state_pub.get_subscription_count() >= 1
            and rogue.wrench_pub.get_subscription_count() >= 1
            and controller.command_pub.get_subscription_count() >= 1
        ),
        TIMEOUT,
    )
    return controller, rogue


# --- controller: /joint_states and /wall/wrench ---------------------------------------------
BAD_STATES: list[tuple[str, dict]] = [
    ("nan position", {"position": [math.nan, 0.0, 0.0]}),
    ("inf velocity", {"velocity": [0.0, -math.inf, 0.0]}),
    ("short position", {"position": [0.1, 0.2]}),
    ("long velocity", {"velocity": [0.1, 0.2, 0.3, 0.4]}),
    ("unknown name", {"names": ["joint1", "joint2", "wrist"]}),
    ("duplicated name", {"names": ["joint1", "joint1", "joint3"]}),
    ("four names", {"names": [*NAMES, "joint4"]}),
    ("empty message", {"names": [], "position": [], "velocity": []}),
    ("no velocity", {"velocity": []}),
]


def publish_each_refused(
    controller: ImpactControllerNode, rogue: Rogue, cases: list[tuple[str, dict]], stamp: int
) -> int:
    """Publish each case's state (label, joint_state fields), 1 ms apart after ``stamp``: each
    must be dropped, counted and left unanswered. Returns the last stamp sent [ns]."""
    for count, (label, fields) in enumerate(cases, start=1):
        stamp += 1_000_000
        rogue.state_pub.publish(joint_state(stamp, **fields))
        assert wait_for(lambda n=count: controller.dropped_states == n, TIMEOUT), label
        assert rogue.answer_for(stamp, timeout=0.2) is None, f"{label} was answered"
    return stamp


def test_controller_drops_and_counts_every_bad_state(controller_rig) -> None:
    controller, rogue = controller_rig
    stamp = publish_each_refused(controller, rogue, BAD_STATES, 1_000_000)
    stamp += 1_000_000
    rogue.state_pub.publish(joint_state(stamp))
    good = rogue.answer_for(stamp)
    assert good is not None and finite(good.effort)
    expected = controller.law.compute(Q, DQ.tolist(), controller.normal).tau_command
    np.testing.assert_allclose(good.effort, expected, rtol=1e-12)
    assert wait_for(lambda: len(rogue.controller_states) > 0, TIMEOUT)
    assert rogue.controller_states[-1].dropped_states == len(BAD_STATES)


def test_controller_maps_reordered_names(controller_rig) -> None:
    controller, rogue = controller_rig
    rogue.state_pub.publish(joint_state(5_000_000))
    ordered = rogue.answer_for(5_000_000)
    order = [2, 0, 1]
    rogue.state_pub.publish(joint_state(6_000_000, [NAMES[i] for i in order], Q[order], DQ[order]))
    mapped = rogue.answer_for(6_000_000)
    assert ordered is not None and mapped is not None, "reordered state was rejected"
    assert controller.dropped_states == 0
    np.testing.assert_allclose(mapped.effort, ordered.effort, rtol=1e-12)


def test_controller_answers_stamps_from_future_and_past_finitely(controller_rig) -> None:
    controller, rogue = controller_rig
    for stamp in (2**31 * 1_000_000_000 - 1, 1, 0, 3_000_000):  # far future, then the past
        rogue.state_pub.publish(joint_state(stamp))
        answer = rogue.answer_for(stamp)
        assert answer is not None, f"no answer for stamp {stamp}"
        assert finite(answer.effort)
    expected = controller.law.compute(Q, DQ.tolist(), controller.normal).tau_command
    np.testing.assert_allclose(answer.effort, expected, rtol=1e-12)


BAD_WRENCHES = [
    (math.nan, 0.0, 0.0),
    (0.0, math.inf, 0.0),
    (0.0, 0.0, -math.inf),
    (1.7e308, 1.7e308, 0.0),  # finite components, overflowing magnitude
]
EXTREME_WRENCHES = [(1e154, -1e154, 0.0), (-1e150, 0.0, 0.0), (1e-320, 0.0, 0.0), (0.0, 0.0, 0.0)]


def test_controller_wrench_faults_keep_the_output_finite(controller_rig) -> None:
    controller, rogue = controller_rig
    stamp = 10_000_000
    for count, force in enumerate(BAD_WRENCHES, start=1):
        rogue.wrench_pub.publish(rogue.wrench(*force))
        assert wait_for(lambda n=count: controller.dropped_wrenches == n, TIMEOUT), force
    rogue.wrench_pub.publish(WrenchStamped())  # an empty message: zero force, no contact
    for force in EXTREME_WRENCHES:
        rogue.wrench_pub.publish(rogue.wrench(*force))
        stamp += 1_000_000
        # the state goes out after the wrench on the same reliable writer: taken after it
        time.sleep(0.05)
        rogue.state_pub.publish(joint_state(stamp))
        answer = rogue.answer_for(stamp)
        assert answer is not None, f"no answer after wrench {force}"
        assert finite(answer.effort), (force, list(answer.effort))
        assert finite(controller.normal) and math.hypot(*controller.normal) == pytest.approx(1.0)
    with rogue.lock:
        assert all(
            finite((*s.tau_command, *s.tau_net, *s.tau_null, s.a_x, s.effective_mass))
            for s in rogue.controller_states
        )


def test_controller_survives_a_10x_flood(controller_rig) -> None:
    controller, rogue = controller_rig
    bad = joint_state(0, position=[math.nan, 0.0, 0.0])

    def publish(i: int) -> None:
        if i % 3 == 0:
            rogue.state_pub.publish(bad)
        else:
            rogue.state_pub.publish(joint_state(1_000_000 * (i + 1)))
        if i % 10 == 0:
            rogue.wrench_pub.publish(rogue.wrench(math.nan if i % 20 else 5.0))

    rate = flood(publish, FLOOD_RATE, FLOOD_SECONDS)
    sent = int(FLOOD_RATE * FLOOD_SECONDS)
    rogue.state_pub.publish(joint_state(10**12))
    assert rogue.answer_for(10**12) is not None, "controller did not answer after the flood"
    with rogue.lock:
        commands = list(rogue.commands)
    assert all(finite(c.effort) for c in commands)
    assert 0 < controller.dropped_states <= (sent + 2) // 3
    assert controller.dropped_wrenches > 0
    assert controller.commands_sent <= sent - sent // 3 + 1
    print(
        f"\ncontroller flood: {rate:.0f} states/s offered for {FLOOD_SECONDS} s, "
        f"{controller.commands_sent} answered, {controller.dropped_states} bad states and "
        f"{controller.dropped_wrenches} bad wrenches counted, the rest dropped by the "
        "depth-1 input queue"
    )


# --- simulator: /joint_commands --------------------------------------------------------------
@pytest.fixture
def sim_rig(ros_context, spin) -> Callable[..., tuple[SimulatorNode, Rogue]]:
    def make(qos: QoSProfile = RELIABLE, **params: object) -> tuple[SimulatorNode, Rogue]:
        sim = SimulatorNode(
            context=ros_context,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
        )
        rogue = Rogue(ros_context, publish_qos=qos)
        rogue.record_simulator()
        spin(sim, rogue)
        assert wait_for(lambda: rogue.command_pub.get_subscription_count() >= 1, TIMEOUT)
        assert wait_for(lambda: sim.count_subscribers("/joint_states") >= 1, TIMEOUT)
        return sim, rogue

    return make


def test_simulator_drops_empty_maps_reordered_and_takes_best_effort(sim_rig) -> None:
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    # lockstep with a long wall-clock timeout: the sim steps only on an answering command
    sim, rogue = sim_rig(
        best_effort,
        mode="lockstep",
        start_run_duration=1e4,
        lockstep_timeout=60.0,
        approach_speed=0.0,
    )
    now = sim.stamp_ns
    rogue.command_pub.publish(JointState())
    assert wait_for(lambda: sim.dropped_commands == 1, TIMEOUT), "empty command not counted"
    assert sim.stamp_ns == now
    order = [2, 0, 1]
    torque = np.array([1.0, -2.0, 0.5])
    rogue.command_pub.publish(
        joint_state(now, [NAMES[i] for i in order], (), (), effort=torque[order])
    )
    assert wait_for(lambda: sim.stamp_ns > now, TIMEOUT), "best-effort / reordered command lost"
    assert sim.dropped_commands == 1
    np.testing.assert_array_equal(sim.stepper.tau, torque)
    assert wait_for(lambda: any(stamp_ns(s) > now for s in rogue.sim_states), TIMEOUT)
    after = next(s for s in rogue.sim_states if stamp_ns(s) > now)
    assert list(after.effort) == torque.tolist()
    # a stamp from the past (an answer to an older state) does not step the simulator
    steps = sim.stepper.steps
    rogue.command_pub.publish(joint_state(now, effort=torque))
    time.sleep(0.2)
    assert sim.stepper.steps == steps


def test_simulator_survives_a_10x_command_flood(sim_rig) -> None:
    sim, rogue = sim_rig(mode="realtime", approach_speed=0.1)
    assert wait_for(lambda: len(rogue.sim_states) > 10, TIMEOUT)
    start = sim.stamp_ns
    dropped0 = sim.dropped_commands

    def publish(i: int) -> None:
        now = sim.stamp_ns
        if i % 2:
            rogue.command_pub.publish(joint_state(now, effort=[math.nan, 1.0, 1.0]))
        elif i % 4 == 0:
            rogue.command_pub.publish(joint_state(now + 10**9, effort=[5.0, 5.0, 5.0]))
        else:
            rogue.command_pub.publish(joint_state(now, effort=[0.1, -0.1, 0.05]))

    rate = flood(publish, FLOOD_RATE, FLOOD_SECONDS)
    assert wait_for(lambda: sim.stamp_ns > start + 100_000_000, TIMEOUT), "sim stopped stepping"
    assert wait_for(lambda: len(rogue.contacts) > 0 and rogue.contacts[-1].dropped_commands > 0)
    with rogue.lock:
        states = [s for s in rogue.sim_states if stamp_ns(s) >= start]
        contacts = list(rogue.contacts)
    assert sim.dropped_commands > dropped0
    assert all(finite((*s.position, *s.velocity, *s.effort)) for s in states)
    # the NaN and future-stamped torques never reached the integrator
    assert all(max(abs(e) for e in s.effort) <= 0.1 for s in states)
    assert not any(c.diverged for c in contacts)
    print(
        f"\nsimulator flood: {rate:.0f} commands/s offered for {FLOOD_SECONDS} s, "
        f"{sim.dropped_commands - dropped0} bad ones counted, sim time advanced "
        f"{(sim.stamp_ns - start) * 1e-9:.3f} s, late steps {sim.late_steps}"
    )


# --- implausible but finite input: refused at the door, counted ---------------------------
IMPLAUSIBLE_STATES: list[tuple[str, dict]] = [
    ("1e308 everywhere", {"position": [1e308] * 3, "velocity": [1e308] * 3}),
    ("1e200 velocity", {"velocity": [1e200, 0.0, 0.0]}),
    ("position past the upper limit", {"position": [math.pi + 1e-3, 0.0, 0.0]}),
    ("position past the lower limit", {"position": [0.0, 0.0, -math.pi - 1e-3]}),
    ("speed above the URDF's 10 rad/s", {"velocity": [0.0, 10.5, 0.0]}),
    ("-1e308 position", {"position": [-1e308, 0.0, 0.0]}),
]


def test_controller_refuses_implausible_states_and_keeps_serving(controller_rig) -> None:
    controller, rogue = controller_rig
    stamp = publish_each_refused(controller, rogue, IMPLAUSIBLE_STATES, 50_000_000)
    assert controller.guard.total == 0, controller.guard.last_error  # refused, not failed
    stamp += 1_000_000
    arm = controller.arm
    edge = [arm.upper_limits[0], 0.0, arm.lower_limits[2]]  # on the limits: plausible
    rogue.state_pub.publish(joint_state(stamp, position=edge, velocity=[9.9, -9.9, 0.0]))
    answer = rogue.answer_for(stamp)
    assert answer is not None and finite(answer.effort)
    assert max(abs(v) for v in answer.effort) <= max(controller.law.torque_limit)


def test_controller_refuses_wrenches_above_max_wall_force(controller_rig) -> None:
    controller, rogue = controller_rig
    limit = controller.max_wall_force
    rogue.wrench_pub.publish(rogue.wrench(-limit * 1.01))
    assert wait_for(lambda: controller.dropped_wrenches == 1, TIMEOUT)
    rogue.wrench_pub.publish(rogue.wrench(-limit * 0.99))  # below: taken, contact
    time.sleep(0.05)
    rogue.state_pub.publish(joint_state(70_000_000))
    assert rogue.answer_for(70_000_000) is not None
    assert controller.dropped_wrenches == 1 and controller.in_contact


def test_simulator_refuses_torques_above_the_effort_limits(sim_rig) -> None:
    sim, rogue = sim_rig(
        mode="lockstep", start_run_duration=1e4, lockstep_timeout=60.0, approach_speed=0.0
    )
    now = sim.stamp_ns
    limit = float(sim._arm.effort_limits[0])
    for count, effort in enumerate(([limit * 1.001, 0.0, 0.0], [0.0, -1e308, 0.0]), start=1):
        rogue.command_pub.publish(joint_state(now, (), (), (), effort=effort))
        assert wait_for(lambda n=count: sim.dropped_commands == n, TIMEOUT), effort
        assert sim.stamp_ns == now, "an implausible torque stepped the simulator"
    rogue.command_pub.publish(joint_state(now, (), (), (), effort=[limit, 0.0, 0.0]))
    assert wait_for(lambda: sim.stamp_ns > now, TIMEOUT), "the limit itself is plausible"
    assert sim.guard.total == 0


# --- an exception inside any kind of callback: handled at the node's edge -----------------
class Injected(RuntimeError):
    """The fault these tests inject."""


def _raise(*_args: object, **_kwargs: object) -> None:
    raise Injected("injected fault")


def test_exception_in_the_controller_state_callback_answers_zero_torque(
    controller_rig, monkeypatch
) -> None:
    controller, rogue = controller_rig
    monkeypatch.setattr(controller.law, "compute", _raise)
    rogue.state_pub.publish(joint_state(80_000_000))
    answer = rogue.answer_for(80_000_000)
    assert answer is not None and list(answer.effort) == [0.0, 0.0, 0.0]
    assert controller.dropped_states == 1 and controller.guard.errors == {"joint_states": 1}

    def failed_state() -> ImpactControllerState | None:
        with rogue.lock:
            return next((s for s in rogue.controller_states if stamp_ns(s) == 80_000_000), None)

    assert wait_for(lambda: failed_state() is not None, TIMEOUT)
    state = failed_state()
    assert "internal error" in state.status and "injected fault" in state.status
    assert state.dropped_states == 1 and not state.active
    monkeypatch.undo()  # the node serves on: the next state gets the law's torque
    rogue.state_pub.publish(joint_state(81_000_000))
    good = rogue.answer_for(81_000_000)
    expected = controller.law.compute(Q, DQ.tolist(), controller.normal).tau_command
    np.testing.assert_allclose(good.effort, expected, rtol=1e-12)


def test_exception_in_the_controller_timer_and_parameter_callbacks(
    controller_rig, monkeypatch
) -> None:
    controller, rogue = controller_rig
    monkeypatch.setattr(controller, "_check_timeout", _raise)
    assert wait_for(lambda: controller.guard.errors.get("timeout_timer", 0) >= 2, TIMEOUT)
    monkeypatch.setattr(controller.law, "set_gains", _raise)
    results = controller.set_parameters([Parameter("h1", value=3.0)])
    assert results[0].successful  # validated; applying it failed and was logged
    assert controller.guard.errors.get("parameters") == 1
    monkeypatch.undo()
    rogue.state_pub.publish(joint_state(90_000_000))
    assert rogue.answer_for(90_000_000) is not None, "the controller stopped serving"


def test_exception_in_the_simulator_callbacks_keeps_it_stepping(sim_rig, monkeypatch) -> None:
    from impact_interfaces.srv import ResetSimulation

    sim, rogue = sim_rig(
        mode="lockstep", start_run_duration=1e4, lockstep_timeout=0.2, approach_speed=0.0
    )
    # the command callback: the command is dropped and counted
    monkeypatch.setattr(sim._stepper, "step", _raise)
    now = sim.stamp_ns
    rogue.command_pub.publish(joint_state(now, (), (), (), effort=[1.0, 0.0, 0.0]))
    # (the guard counts the error, then gives the safe answer on the node's thread: both)
    assert wait_for(
        lambda: sim.guard.errors.get("joint_commands") == 1 and sim.dropped_commands == 1,
        TIMEOUT,
    ), (sim.guard.errors, sim.dropped_commands)
    # lockstep never steps without a command: the state waits (no zero-torque step)
    assert sim.timeout_steps == 0 and sim.stamp_ns == now
    monkeypatch.undo()
    rogue.command_pub.publish(joint_state(now, (), (), (), effort=[1.0, 0.0, 0.0]))
    assert wait_for(lambda: sim.stamp_ns > now, TIMEOUT), "the simulator stopped stepping"
    # the reset service: success = false with the reason, the state unchanged
    monkeypatch.setattr(sim, "_check_substep", _raise)
    client = rogue.create_client(ResetSimulation, "/impact_sim/reset")
    assert client.wait_for_service(timeout_sec=TIMEOUT)
    q_before = sim.stepper.q.copy()
    future = client.call_async(ResetSimulation.Request())
    assert wait_for(future.done, TIMEOUT)
    response = future.result()
    assert not response.success and response.message.startswith("internal error")
    np.testing.assert_array_equal(sim.stepper.q[:3], q_before[:3])
    monkeypatch.undo()
    future = client.call_async(ResetSimulation.Request())
    assert wait_for(future.done, TIMEOUT) and future.result().success
