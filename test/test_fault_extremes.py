"""The whole float64 range on every input of the simulator and the controller (hypothesis).

Property tests: each generated message or request is handed to the callback the node registered
(what its executor calls, guard included), with finite extremes (±1e308, 5e-324, −0.0, values
just outside the limits), NaN and inf, long arrays (10 000 entries) and long and duplicated
names. Properties: nothing raises inside the node (every refusal is by design, at the door),
every published number is finite and within ``torque_limit``, every drop is counted, and a
refused request changes nothing. A last test sends the two messages that used to end the
controller process to the executables serving a running simulator.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from impact_common.processes import NodeProcess
from impact_common.testing import joint_state, wait_for
from impact_control.controller_node import ImpactControllerNode
from impact_interfaces.msg import ImpactControllerState
from impact_interfaces.srv import ResetSimulation
from impact_sim.simulator_node import SimulatorNode

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

NAMES = ["joint1", "joint2", "joint3"]
LIMIT = math.pi
SETTINGS = settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

#: The float64 range: extremes, specials, values at and just past the limits (±π rad,
#: 10 rad/s, 1000 N m), and ordinary ones.
EDGES = [
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    1e-308,
    1e308,
    -1e308,
    1.7976931348623157e308,
    math.nan,
    math.inf,
    -math.inf,
    3.14159265,
    3.1415927,
    -3.1415927,
    10.0,
    10.000001,
    -10.000001,
    1000.0,
    1000.0001,
    -1000.0001,
]
floats = st.one_of(st.sampled_from(EDGES), st.floats(), st.floats(-4.0, 4.0))
arrays = st.one_of(
    st.lists(floats, min_size=3, max_size=3),
    st.lists(floats, min_size=0, max_size=5),
    st.just([0.1] * 10_000),
)
names = st.one_of(
    st.just(NAMES),
    st.just([]),
    st.permutations(NAMES),
    st.just(["joint1", "joint1", "joint3"]),
    st.just(["j" * 10_000, "joint2", "joint3"]),
    st.just([f"joint{i}" for i in range(10_000)]),
    st.lists(st.text(max_size=20), max_size=4),
)


def _state(name, position, velocity, effort=(), stamp_ns: int = 1_000_000) -> JointState:
    return joint_state(stamp_ns, name, position, velocity, effort)


def _callback(node: Node, topic: str):
    """The callback the node registered for ``topic`` (what its executor calls)."""
    # the hot inputs live on the node's hot-path helper (impact_common.hot_path)
    subscriptions = [*node.subscriptions, *node.hot_path.helper.subscriptions]
    return next(s.callback for s in subscriptions if s.topic_name == topic)


def _service(node: Node, name: str):
    """The callback of the service ``name`` (its full name, as resolved in the node's namespace)."""
    return next(s.callback for s in node.services if s.service_name == name)


def finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


@pytest.fixture
def controller(ros_context) -> Iterator[ImpactControllerNode]:
    node = ImpactControllerNode(
        context=ros_context, parameter_overrides=[Parameter("activation", value="always")]
    )
    yield node
    node.destroy_node()


@pytest.fixture
def simulator(ros_context) -> Iterator[SimulatorNode]:
    node = SimulatorNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("mode", value="lockstep"),
            Parameter("start_run_duration", value=1e4),
            Parameter("lockstep_timeout", value=60.0),
        ],
    )
    yield node
    node.destroy_node()


@SETTINGS
@given(name=names, position=arrays, velocity=arrays)
def test_controller_joint_states(controller, name, position, velocity) -> None:
    on_state = _callback(controller, "/joint_states")
    sent, dropped = controller.commands_sent, controller.dropped_states
    on_state(_state(name, position, velocity))
    assert controller.guard.total == 0, controller.guard.last_error
    if controller.dropped_states == dropped + 1:
        assert controller.commands_sent == sent  # refused: never reached the maths
        return
    assert controller.dropped_states == dropped and controller.commands_sent == sent + 1
    effort = list(controller._command.effort)
    assert finite(effort)
    assert all(abs(t) <= lim for t, lim in zip(effort, controller.law.torque_limit, strict=True))
    state = controller._state_msg
    assert finite((*state.tau_net, *state.tau_null, state.a_x, state.effective_mass))
    assert finite((state.condition, state.effective_mass_locked, state.latency))


@SETTINGS
@given(force=st.tuples(floats, floats, floats))
def test_controller_wrenches(controller, force) -> None:
    from geometry_msgs.msg import WrenchStamped

    msg = WrenchStamped()
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = force
    dropped = controller.dropped_wrenches
    controller._on_wrench(msg)
    magnitude = math.sqrt(sum(f * f for f in force))
    if not magnitude <= controller.max_wall_force:
        assert controller.dropped_wrenches == dropped + 1
    else:
        assert controller.dropped_wrenches == dropped
    assert finite(controller.normal) and math.hypot(*controller.normal) == pytest.approx(1.0)
    _callback(controller, "/joint_states")(_state(NAMES, [1.0, -1.0, -1.0], [0.0] * 3))
    assert controller.guard.total == 0 and finite(controller._command.effort)


@SETTINGS
@given(
    gains=st.fixed_dictionaries(
        {},
        optional={
            "kd": st.lists(floats, min_size=0, max_size=4),
            "h1": floats,
            "h2": floats,
            "torque_limit": st.lists(floats, min_size=0, max_size=4),
        },
    )
)
def test_controller_parameters(controller, gains) -> None:
    before = {k: controller.get_parameter(k).value for k in ("kd", "h1", "h2", "torque_limit")}
    params = [Parameter(k, value=[float(x) for x in v] if isinstance(v, list) else float(v))
              for k, v in gains.items()]  # fmt: skip
    results = controller.set_parameters(params) if params else []
    for param, result in zip(params, results, strict=True):
        value = controller.get_parameter(param.name).value
        if not result.successful:  # refused with a reason, the old value kept
            assert result.reason and list(np.atleast_1d(value)) == list(
                np.atleast_1d(before[param.name])
            )
    _callback(controller, "/joint_states")(_state(NAMES, [1.0, -1.0, -1.0], [0.1, -0.2, 0.3]))
    assert controller.guard.total == 0, controller.guard.last_error
    effort = list(controller._command.effort)
    assert finite(effort)
    assert all(abs(t) <= lim for t, lim in zip(effort, controller.law.torque_limit, strict=True))


@SETTINGS
@given(name=names, effort=arrays, future=st.booleans())
def test_simulator_commands(simulator, name, effort, future) -> None:
    on_command = _callback(simulator, "/joint_commands")
    now, dropped = simulator.stamp_ns, simulator.dropped_commands
    on_command(_state(name, (), (), effort, stamp_ns=now + (1_000_000 if future else 0)))
    assert simulator.guard.total == 0, simulator.guard.last_error
    stepper = simulator.stepper
    if simulator.dropped_commands == dropped + 1:
        assert simulator.stamp_ns == now  # refused: not applied
    else:
        assert simulator.stamp_ns == now + 1_000_000 and simulator.dropped_commands == dropped
        assert np.all(np.abs(stepper.tau) <= simulator._arm.effort_limits)
    assert finite((*stepper.q, *stepper.dq, *stepper.tau)) and not stepper.diverged


reset_vectors = st.tuples(floats, floats, floats)


@SETTINGS
@given(
    name=names,
    position=arrays,
    velocity=arrays,
    approach_speed=floats,
    move_wall=st.booleans(),
    wall_point=reset_vectors,
    wall_normal=reset_vectors,
    run_duration=floats,
)
def test_simulator_resets(
    simulator,
    name,
    position,
    velocity,
    approach_speed,
    move_wall,
    wall_point,
    wall_normal,
    run_duration,
) -> None:
    on_reset = _service(simulator, "/impact_sim/reset")
    request = ResetSimulation.Request()
    request.state = _state(name, position, velocity)
    request.approach_speed = approach_speed
    request.move_wall = move_wall
    request.wall_point.x, request.wall_point.y, request.wall_point.z = wall_point
    request.wall_normal.x, request.wall_normal.y, request.wall_normal.z = wall_normal
    request.run_duration = run_duration
    s = simulator.stepper
    before = (s.q.copy(), s.dq.copy(), s.wall, simulator.stamp_ns, simulator._lockstep.pause_step)
    response = on_reset(request, ResetSimulation.Response())
    assert simulator.guard.total == 0, simulator.guard.last_error
    assert response.message and "internal error" not in response.message
    if not response.success:
        np.testing.assert_array_equal(s.q, before[0])
        np.testing.assert_array_equal(s.dq, before[1])
        assert s.wall == before[2] and simulator.stamp_ns == before[3]
        assert simulator._lockstep.pause_step == before[4]  # no run started either
    else:
        assert finite((*s.q, *s.dq, *s.wall.point, *s.wall.normal))
        assert np.all(np.abs(s.dq) <= simulator._speed_limits)
        # and it steps from there without diverging
        _callback(simulator, "/joint_commands")(
            _state(NAMES, (), (), [0.0] * 3, stamp_ns=simulator.stamp_ns)
        )
        assert finite((*s.q, *s.dq)) and simulator.guard.total == 0


# --- the executables: the messages that used to end the controller --------------------------
class Rogue(Node):
    """Publishes the two messages and records the controller's output."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("extremes_rogue", **kwargs)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.lock = threading.Lock()
        self.commands: list[tuple[float, ...]] = []
        self.dropped = 0
        self.pub = self.create_publisher(JointState, "/joint_states", qos)
        self.create_subscription(JointState, "/joint_commands", self._on_command, qos)
        self.create_subscription(
            ImpactControllerState, "/impact_controller/state", self._on_state, qos
        )

    def _on_command(self, msg: JointState) -> None:
        with self.lock:
            self.commands.append(tuple(msg.effort))

    def _on_state(self, msg: ImpactControllerState) -> None:
        with self.lock:
            self.dropped = max(self.dropped, msg.dropped_states)


@pytest.mark.slow
def test_huge_states_leave_the_controller_process_serving(
    ros_context, spinner_factory, tmp_path
) -> None:
    rogue = Rogue(context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(rogue)
    spinner_factory(executor)
    controller = NodeProcess(
        "impact_control",
        "impact_controller",
        ["-p", "activation:=always"],
        log_path=tmp_path / "controller.log",
    )
    sim = NodeProcess(
        "impact_sim", "simulator", ["-p", "mode:=realtime"], log_path=tmp_path / "sim.log"
    )
    logs = lambda: (tmp_path / "controller.log").read_text()  # noqa: E731
    with controller, sim:
        assert wait_for(lambda: len(rogue.commands) > 20, 30.0), logs()
        assert wait_for(lambda: rogue.pub.get_subscription_count() >= 1, 30.0)
        for expected, (position, velocity) in enumerate(
            (([1e308] * 3, [1e308] * 3), ([1.0, -1.0, -1.0], [1e200, 0.0, 0.0])), start=1
        ):
            # beside the simulator's 1 kHz states on a depth-1 reader, one may be overwritten
            # before it is taken: send it until the controller has counted it
            for _ in range(50):
                rogue.pub.publish(_state(NAMES, position, velocity, stamp_ns=10**15))
                if wait_for(lambda n=expected: rogue.dropped >= n, 0.2):
                    break
            assert rogue.dropped >= expected, logs()
        with rogue.lock:
            count = len(rogue.commands)
        assert wait_for(lambda: len(rogue.commands) > count + 50, 30.0), "controller stopped"
        assert controller.running(), logs()
        with rogue.lock:
            commands = list(rogue.commands)
    assert all(finite(c) and max(map(abs, c), default=0.0) <= 1000.0 for c in commands)
    assert "dropped joint state" in logs()
