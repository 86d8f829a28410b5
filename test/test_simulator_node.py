"""Launch-free integration tests of the `impact_sim` node: real rclpy over DDS, spun in the test.

A test node in the same context plays the controller: it records every published topic and, in
lockstep mode, answers each joint state with a command stamped with that state's stamp.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from impact_common.hot_loop import executor_for
from impact_common.params import ParameterConfigError
from impact_common.testing import Spinner, wait_for
from impact_dynamics import ArmModel, effective_mass_free, operational_inertia
from impact_interfaces.msg import ContactState
from impact_interfaces.srv import ResetSimulation
from impact_sim.simulator_node import SimulatorNode

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

PAPER_Q = np.radians([60.0, -60.0, -60.0])
NAMES = ["joint1", "joint2", "joint3"]
TIMEOUT = 30.0  # [s] generous: the machine is shared


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class Controller(Node):
    """Records the simulator's topics; answers states with ``torque(state)`` when enabled."""

    def __init__(self, context) -> None:
        super().__init__("test_controller", context=context)
        qos = QoSProfile(depth=100)
        self.lock = threading.Lock()
        self.states: list[JointState] = []
        self.contacts: list[ContactState] = []
        self.wrenches: list[WrenchStamped] = []
        self.clocks: list[Clock] = []
        self.torque: Callable[[JointState], list[float]] | None = None
        self.command_pub = self.create_publisher(JointState, "/joint_commands", qos)
        self.create_subscription(JointState, "/joint_states", self._on_state, qos)
        self.create_subscription(
            ContactState, "/impact_sim/contact", self._store(self.contacts), qos
        )
        self.create_subscription(WrenchStamped, "/wall/wrench", self._store(self.wrenches), qos)
        self.create_subscription(Clock, "/clock", self._store(self.clocks), qos)
        self.reset_client = self.create_client(ResetSimulation, "/impact_sim/reset")

    def _store(self, target: list) -> Callable:
        def store(msg) -> None:
            with self.lock:
                target.append(msg)

        return store

    def _on_state(self, msg: JointState) -> None:
        with self.lock:
            self.states.append(msg)
        if self.torque is not None:
            self.send(msg.header.stamp, self.torque(msg))

    def send(self, stamp, effort, names=NAMES) -> None:
        cmd = JointState()
        cmd.header.stamp = stamp
        cmd.name = list(names)
        cmd.effort = [float(e) for e in effort]
        self.command_pub.publish(cmd)

    def clear(self) -> None:
        with self.lock:
            for target in (self.states, self.contacts, self.wrenches, self.clocks):
                target.clear()

    def since(self, target: list, start_ns: int) -> list:
        with self.lock:
            return [m for m in target if stamp_ns(m) >= start_ns]

    def reset(self, **fields) -> ResetSimulation.Response:
        assert self.reset_client.wait_for_service(timeout_sec=TIMEOUT)
        request = ResetSimulation.Request()
        for key, value in fields.items():
            setattr(request, key, value)
        future = self.reset_client.call_async(request)
        assert wait_for(future.done, TIMEOUT), "reset did not answer"
        return future.result()


@pytest.fixture
def make_sim(ros_context) -> Iterator[Callable[..., tuple]]:
    """Build (simulator, controller) spun by one executor in a background thread.

    The executor is the one the simulator's ``executor`` parameter selects, as in its
    executable: the HotLoop unless ``executor="single_threaded"``.
    """
    made: list[Node] = []
    spinners: list[Spinner] = []
    executors: list = []

    def make(**params) -> tuple[SimulatorNode, Controller]:
        params.setdefault("mode", "lockstep")
        params.setdefault("start_run_duration", 1e4)
        controller = Controller(ros_context)
        sim = SimulatorNode(
            context=ros_context,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
        )
        made.extend([sim, controller])
        executor = executor_for(sim)(context=ros_context)
        executors.append(executor)
        executor.add_node(sim)
        executor.add_node(controller)
        spinners.append(Spinner(executor).__enter__())
        assert wait_for(lambda: controller.command_pub.get_subscription_count() > 0, TIMEOUT)
        assert wait_for(lambda: sim.count_subscribers("/joint_states") > 0, TIMEOUT)
        return sim, controller

    yield make
    for spinner in spinners:  # stop spinning before the nodes go away
        spinner.stop()
    for executor in executors:
        executor.shutdown()
    for node in made:
        node.destroy_node()


def joint_state(position=(), velocity=(), names=NAMES) -> JointState:
    msg = JointState()
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    return msg


def run_impact(controller: Controller, *, steps: int, **reset_fields) -> tuple[int, list, list]:
    """Reset, answer states with zero torque, collect ``steps`` states; return start and msgs."""
    controller.torque = lambda _state: [0.0, 0.0, 0.0]
    response = controller.reset(**reset_fields)
    assert response.success, response.message
    start = stamp_ns(response)
    assert wait_for(lambda: len(controller.since(controller.contacts, start)) >= steps, TIMEOUT)
    states = controller.since(controller.states, start)[:steps]
    contacts = controller.since(controller.contacts, start)[:steps]
    return start, states, contacts


# --- time and the wall ---------------------------------------------------------------------
def test_sim_time_1khz_and_wrench_is_spring_force(make_sim) -> None:
    _sim, controller = make_sim()
    assert wait_for(lambda: len(controller.clocks) > 0, TIMEOUT)
    assert stamp_ns(controller.states[0]) < 1_000_000_000  # sim time starts at 0, not wall time
    start, states, _ = run_impact(
        controller, steps=60, state=joint_state(PAPER_Q), approach_speed=0.1
    )
    stamps = [stamp_ns(s) for s in states]
    assert np.all(np.diff(stamps) == 1_000_000), "one state per 1 ms of sim time"
    with controller.lock:
        wrenches = {stamp_ns(w): w for w in controller.wrenches if stamp_ns(w) >= start}
        clocks = {c.clock.sec * 10**9 + c.clock.nanosec for c in controller.clocks}
    assert set(stamps) <= clocks
    arm, k_e = ArmModel(), 1e5
    in_contact = out_of_contact = 0
    for state in states:
        wrench = wrenches[stamp_ns(state)]
        assert wrench.header.frame_id == "world"
        x = arm.tip_position(np.array(state.position))[0] - 2.0  # independent of the sim
        expected = k_e * x * -1.0 if x > 0 else 0.0
        assert wrench.wrench.force.x == pytest.approx(expected, abs=1e-6)
        assert wrench.wrench.force.y == pytest.approx(0.0, abs=1e-9)
        in_contact += x > 0
        out_of_contact += x <= 0
    assert in_contact > 10 and out_of_contact > 10  # saw the impact and the rebound


def test_undamped_peak_penetration_from_effective_mass(make_sim) -> None:
    _sim, controller = make_sim()
    _, _, contacts = run_impact(
        controller, steps=30, state=joint_state(PAPER_Q), approach_speed=0.1
    )
    x = np.array([c.penetration for c in contacts])
    k = int(np.argmax(x))
    # parabola through the three samples around the 1 kHz maximum
    a, b, c = x[k - 1], x[k], x[k + 1]
    peak = b + (a - c) ** 2 / (8.0 * (2.0 * b - a - c))
    arm = ArmModel()
    kin = arm.kinematics(PAPER_Q)
    m_eff = effective_mass_free(operational_inertia(kin.J, kin.H_inv).M_inv, np.array([1.0, 0]))
    assert peak == pytest.approx(0.1 * math.sqrt(m_eff / 1e5), rel=5e-3)
    assert all(c.in_contact == (c.penetration > 0) for c in contacts)
    assert max(c.normal_force for c in contacts) == pytest.approx(1e5 * peak, rel=5e-3)


def test_free_flight_conserves_energy(make_sim) -> None:
    _sim, controller = make_sim()
    dq = [0.4, -0.3, 0.6]
    wall = {"move_wall": True}
    request = ResetSimulation.Request()
    request.wall_point.x, request.wall_normal.x = 50.0, -1.0
    wall.update(wall_point=request.wall_point, wall_normal=request.wall_normal)
    _, states, contacts = run_impact(controller, steps=500, state=joint_state(PAPER_Q, dq), **wall)
    arm = ArmModel()
    energy = [arm.kinetic_energy(np.array(s.position), np.array(s.velocity)) for s in states]
    assert energy[0] == pytest.approx(arm.kinetic_energy(PAPER_Q, np.array(dq)))
    assert max(abs(e - energy[0]) for e in energy) / energy[0] < 1e-6
    assert not any(c.in_contact for c in contacts)
    assert np.ptp([s.position[0] for s in states]) > 0.1  # it moved


# --- reset -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"state": joint_state([math.nan, 0.0, 0.0])}, "non-finite"),
        ({"state": joint_state([0.1, 0.2])}, "values"),
        ({"state": joint_state(PAPER_Q, names=["a", "b", "c"])}, "unknown"),
        ({"state": joint_state([0.0, 0.0, 0.0])}, "inside the wall"),
        ({"state": joint_state([4.0, 0.0, 0.0])}, "limits"),
        ({"state": joint_state(PAPER_Q), "approach_speed": -1.0}, "approach_speed"),
        ({"state": joint_state(PAPER_Q, [0.0, math.inf, 0.0])}, "non-finite"),
        ({"move_wall": True}, "non-zero"),  # zero normal
        ({"approach_speed": math.nan}, "approach_speed"),
    ],
)
def test_reset_refuses_invalid_requests_and_changes_nothing(make_sim, fields, match) -> None:
    sim, controller = make_sim(approach_speed=0.0)  # at rest: the state stays put
    before = (sim.stepper.q.copy(), sim.stepper.dq.copy(), sim.stepper.wall)
    response = controller.reset(**fields)
    assert not response.success
    assert match in response.message
    np.testing.assert_array_equal(sim.stepper.q, before[0])
    np.testing.assert_array_equal(sim.stepper.dq, before[1])
    assert sim.stepper.wall == before[2]


def test_reset_maps_reordered_names_and_moves_wall(make_sim) -> None:
    _sim, controller = make_sim()
    request = ResetSimulation.Request()
    request.wall_point.x, request.wall_point.y = 2.9, 0.0
    request.wall_normal.x, request.wall_normal.y = -2.0, 0.0
    q = [0.5, -0.4, -0.3]
    response = controller.reset(
        state=joint_state(
            [q[2], q[0], q[1]], [0.3, 0.1, 0.2], names=["joint3", "joint1", "joint2"]
        ),
        move_wall=True,
        wall_point=request.wall_point,
        wall_normal=request.wall_normal,
    )
    assert response.success, response.message
    start = stamp_ns(response)
    assert wait_for(lambda: len(controller.since(controller.contacts, start)) > 0, TIMEOUT)
    state = controller.since(controller.states, start)[0]
    contact = controller.since(controller.contacts, start)[0]
    np.testing.assert_allclose(state.position, q)
    np.testing.assert_allclose(state.velocity, [0.1, 0.2, 0.3])
    assert (contact.wall_point.x, contact.wall_normal.x) == (2.9, -1.0)


# --- commands ------------------------------------------------------------------------------
def test_bad_commands_are_dropped_and_never_applied(make_sim) -> None:
    sim, controller = make_sim(approach_speed=0.0)
    bad: list[tuple[list[float], list[str]]] = [
        ([math.nan, 0.0, 0.0], NAMES),
        ([math.inf, 0.0, 0.0], NAMES),
        ([1.0, 2.0], NAMES[:2]),
        ([1.0, 2.0, 3.0], ["joint1", "joint2", "elbow"]),
        ([1.0, 2.0, 3.0, 4.0], [*NAMES, "joint4"]),
    ]
    controller.torque = None
    start = sim.stamp_ns
    assert wait_for(lambda: len(controller.states) > 0, TIMEOUT)
    future = controller.states[-1].header.stamp
    future.sec += 100
    bad.append(([1.0, 1.0, 1.0], NAMES))
    for count, (effort, names) in enumerate(bad, start=1):
        with controller.lock:
            stamp = controller.states[-1].header.stamp
        controller.send(future if count == len(bad) else stamp, effort, names)
        # depth-1 QoS: wait for each to be taken before sending the next
        assert wait_for(lambda n=count: sim.dropped_commands == n, TIMEOUT), sim.dropped_commands
    # lockstep: a refused command steps nothing; the state waits, is sent again after
    # lockstep_timeout, and a good (zero) answer steps it
    assert sim.stamp_ns == start and sim.timeout_steps == 0
    controller.torque = lambda _state: [0.0, 0.0, 0.0]
    assert wait_for(lambda: len(controller.since(controller.contacts, start)) > 3, TIMEOUT)
    assert controller.contacts[-1].dropped_commands == len(bad)
    with controller.lock:
        for state in controller.states:
            assert list(state.effort) == [0.0, 0.0, 0.0]
            assert all(math.isfinite(v) for v in (*state.position, *state.velocity))


def test_lockstep_applies_the_answering_command(make_sim) -> None:
    # a long wall-clock timeout: a loaded machine must not make the sim step on its own
    sim, controller = make_sim(approach_speed=0.0, lockstep_timeout=2.0)
    controller.torque = lambda _state: [1.0, -2.0, 0.5]
    start = sim.stamp_ns
    assert wait_for(lambda: len(controller.since(controller.states, start)) > 50, TIMEOUT)
    states = controller.since(controller.states, start)[5:50]
    assert all(list(s.effort) == [1.0, -2.0, 0.5] for s in states)
    assert np.all(np.diff([stamp_ns(s) for s in states]) == 1_000_000)


def test_realtime_holds_command_then_times_out_to_zero(make_sim) -> None:
    sim, controller = make_sim(mode="realtime", approach_speed=0.0, command_timeout=0.2)
    assert wait_for(lambda: len(controller.states) > 5, TIMEOUT)
    sent = sim.stamp_ns  # answer the newest state (the sim may be a step further: fine)
    stamp = controller.states[-1].header.stamp
    stamp.sec, stamp.nanosec = divmod(sent, 1_000_000_000)
    controller.send(stamp, [3.0, 0.0, 0.0])
    assert wait_for(lambda: controller.since(controller.states, sent + 300_000_000), TIMEOUT)
    efforts = {stamp_ns(s): list(s.effort) for s in controller.since(controller.states, sent)}
    applied = [t for t, e in efforts.items() if e == [3.0, 0.0, 0.0]]
    assert applied, "the command was held"
    # effort of state k is the torque applied from k-1 to k: held while the command is at most
    # command_timeout older than the state it is applied to, then zero
    assert max(applied) - sent <= 201_000_000
    assert all(e == [0.0, 0.0, 0.0] for t, e in efforts.items() if t > sent + 201_000_000)
    assert sim.timeout_steps > 0


# --- divergence guard ----------------------------------------------------------------------
def test_divergence_guard_reports_and_reset_recovers(make_sim) -> None:
    sim, controller = make_sim(max_penetration=2e-4)
    controller.torque = lambda _state: [0.0, 0.0, 0.0]
    assert wait_for(lambda: controller.contacts and controller.contacts[-1].diverged, TIMEOUT)
    last = controller.contacts[-1]
    assert "max_penetration" in last.status
    assert 0 < last.penetration <= 2e-4
    frozen = sim.stepper.q.copy()
    steps = sim.stepper.steps
    assert wait_for(lambda: sim.stepper.steps > steps + 5, TIMEOUT)  # keeps publishing
    np.testing.assert_array_equal(sim.stepper.q, frozen)
    response = controller.reset(approach_speed=0.0)
    assert response.success and response.was_diverged
    assert "max_penetration" in response.previous_status
    assert not sim.stepper.diverged
    again = controller.reset(approach_speed=0.0)
    assert not again.was_diverged


# --- parameters ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"mode": "fast"}, "mode"),
        ({"wall_stiffness": -1.0}, "wall_stiffness"),
        ({"substep": 3e-4}, "whole multiple"),
        ({"wall_normal": [0.0, 0.0]}, "wall_normal"),
        ({"wall_point": [1.5, 0.0]}, "inside the wall"),
        ({"contact_model": "rubber"}, "contact_model"),
        ({"initial_position_deg": [60.0, -60.0]}, "initial_position_deg"),
        ({"wall_stiffness": "stiff"}, "wrong type"),
        ({"realtime_priority": 100}, "realtime_priority"),
        ({"realtime_priority": -1}, "realtime_priority"),
    ],
)
def test_invalid_parameters_refused_at_start(ros_context, params, match) -> None:
    with pytest.raises(ParameterConfigError, match=match):
        SimulatorNode(
            context=ros_context,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
        )
