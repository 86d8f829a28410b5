"""The impact_controller node alone, driven over DDS by a test node (no simulator).

Each test spins the controller and a rig node in one executor thread and talks to the controller
through its topics and its parameter services, the way a user or the simulator would.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from impact_common.hot_loop import executor_for
from impact_common.params import ParameterConfigError
from impact_common.testing import RecordingNode, joint_state, wait_for
from impact_control.controller_node import ImpactControllerNode
from impact_control.law import ImpactControlLaw
from impact_dynamics import ArmModel
from impact_interfaces.msg import ImpactControllerState

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

NAMES = ["joint1", "joint2", "joint3"]
Q = np.radians([60.0, -60.0, -60.0])
DQ = np.array([0.05, -0.1, 0.2])


class Rig(RecordingNode):
    """Publishes joint states and wrenches, records what the controller sends."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("control_test_rig", **kwargs)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.state_pub = self.create_publisher(JointState, "/joint_states", qos)
        self.wrench_pub = self.create_publisher(WrenchStamped, "/wall/wrench", qos)
        self.commands: list[JointState] = self.record(JointState, "/joint_commands", qos)
        self.states: list[ImpactControllerState] = self.record(
            ImpactControllerState, "/impact_controller/state", qos
        )
        self.params = AsyncParameterClient(self, "impact_controller")
        self._t = 0

    def send_state(self, q=Q, dq=DQ, names=NAMES, stamp_ns: int | None = None) -> int:
        """Publish a joint state; return its stamp [ns]."""
        self._t += 1_000_000
        stamp = self._t if stamp_ns is None else stamp_ns
        self.state_pub.publish(joint_state(stamp, names, q, dq))
        return stamp

    def send_wrench(self, fx: float, fy: float = 0.0) -> None:
        msg = WrenchStamped()
        msg.wrench.force.x, msg.wrench.force.y = fx, fy
        self.wrench_pub.publish(msg)

    def command_for(self, stamp_ns: int, timeout: float = 10.0) -> JointState | None:
        def find() -> JointState | None:
            with self.lock:
                for c in self.commands:
                    if c.header.stamp.sec * 1_000_000_000 + c.header.stamp.nanosec == stamp_ns:
                        return c
            return None

        wait_for(lambda: find() is not None, timeout)
        return find()

    def set_params(self, **values: object) -> list:
        future = self.params.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        assert wait_for(future.done, 10.0), "parameter service did not answer"
        return future.result().results


@pytest.fixture
def rig_factory(ros_context, spinner_factory) -> Iterator:
    """Make (controller, rig) spinning in one executor; overrides are controller parameters.

    The executor is the one the controller's ``executor`` parameter selects, as in its
    executable: the HotLoop unless ``executor="single_threaded"``.
    """
    made: list[Node] = []
    executors: list = []
    spinners: list = []

    def make(**overrides: object) -> tuple[ImpactControllerNode, Rig]:
        controller = ImpactControllerNode(
            context=ros_context,
            parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
        )
        rig = Rig(context=ros_context)
        made.extend([controller, rig])
        executor = executor_for(controller)(context=ros_context)
        executors.append(executor)
        executor.add_node(controller)
        executor.add_node(rig)
        spinners.append(spinner_factory(executor))
        assert wait_for(
            lambda: (
                rig.state_pub.get_subscription_count() >= 1
                and rig.wrench_pub.get_subscription_count() >= 1
                and controller.command_pub.get_subscription_count() >= 1
            ),
            10.0,
        ), "controller and rig did not match"
        assert rig.params.wait_for_services(10.0)
        return controller, rig

    yield make
    for spinner in spinners:  # stop spinning before the nodes go away
        spinner.stop()
    for executor in executors:
        executor.shutdown()
    for node in made:
        node.destroy_node()


def test_command_answers_each_state_with_the_law(rig_factory) -> None:
    _controller, rig = rig_factory(activation="always", h1=3.0, h2=0.5)
    law = ImpactControlLaw(ArmModel(), h1=3.0, h2=0.5, torque_limit=(1000.0,) * 3)
    expected = law.compute(Q, DQ.tolist()).tau_command
    for _ in range(3):
        stamp = rig.send_state()
        cmd = rig.command_for(stamp)
        assert cmd is not None, "no command with the state's stamp"
        assert list(cmd.name) == NAMES
        np.testing.assert_allclose(cmd.effort, expected, rtol=1e-12)
    assert wait_for(lambda: len(rig.states) >= 3)
    state = rig.states[-1]
    assert state.active and len(state.tau_command) == 3
    np.testing.assert_allclose(np.add(state.tau_net, state.tau_null), state.tau_command)
    assert state.a_x > 0 and state.effective_mass > 0 and state.compute_time > 0
    assert state.latency >= state.compute_time
    assert (state.contact_normal.x, state.contact_normal.y) == (-1.0, 0.0)


def test_reordered_names_are_mapped(rig_factory) -> None:
    controller, rig = rig_factory(activation="always")
    reference = rig.command_for(rig.send_state())
    order = [2, 0, 1]
    stamp = rig.send_state(Q[order], DQ[order], [NAMES[i] for i in order])
    cmd = rig.command_for(stamp)
    assert cmd is not None and controller.dropped_states == 0
    np.testing.assert_allclose(cmd.effort, reference.effort, rtol=1e-12)


@pytest.mark.parametrize(
    "bad",
    [
        {"dq": [math.nan, 0.0, 0.0]},
        {"q": [0.1, math.inf, 0.0]},
        {"dq": [0.0, 0.0]},
        {"names": ["joint1", "joint2", "elbow"]},
    ],
    ids=["nan-velocity", "inf-position", "short-velocity", "unknown-name"],
)
def test_bad_state_is_dropped_and_counted(rig_factory, bad: dict) -> None:
    controller, rig = rig_factory(activation="always")
    stamp = rig.send_state(**bad)
    assert wait_for(lambda: controller.dropped_states == 1)
    good = rig.send_state()
    assert rig.command_for(good) is not None
    with rig.lock:
        assert all(
            c.header.stamp.sec * 1_000_000_000 + c.header.stamp.nanosec != stamp
            for c in rig.commands
        )
        assert all(math.isfinite(v) for c in rig.commands for v in c.effort)
    assert wait_for(lambda: rig.states and rig.states[-1].dropped_states == 1)


def test_on_contact_activation_and_release(rig_factory) -> None:
    controller, rig = rig_factory(contact_force_threshold=5.0, release_time=0.005)
    cmd = rig.command_for(rig.send_state())
    assert list(cmd.effort) == [0.0, 0.0, 0.0]  # free motion: zero torque
    rig.send_wrench(3.0)  # below threshold
    assert wait_for(lambda: not controller.in_contact)
    assert list(rig.command_for(rig.send_state()).effort) == [0.0, 0.0, 0.0]
    rig.send_wrench(-40.0, 30.0)  # the wall pushes along its normal (-0.8, 0.6)
    assert wait_for(lambda: controller.in_contact)
    cmd = rig.command_for(rig.send_state())
    assert any(abs(v) > 0 for v in cmd.effort)
    assert wait_for(lambda: rig.states and rig.states[-1].in_contact)
    state = rig.states[-1]
    assert state.active
    assert (state.contact_normal.x, state.contact_normal.y) == pytest.approx((-0.8, 0.6))
    rig.send_wrench(0.0)
    assert wait_for(lambda: not controller.in_contact)
    # still active within release_time (stamps are 1 ms apart), free again after it
    assert any(abs(v) > 0 for v in rig.command_for(rig.send_state()).effort)
    for _ in range(10):
        last = rig.send_state()
    assert list(rig.command_for(last).effort) == [0.0, 0.0, 0.0]
    assert controller.normal == pytest.approx((-0.8, 0.6))  # last known normal kept


def test_bad_wrench_is_counted(rig_factory) -> None:
    controller, rig = rig_factory()
    rig.send_wrench(math.nan)
    assert wait_for(lambda: controller.dropped_wrenches == 1)
    assert not controller.in_contact


def test_runtime_gains_validated(rig_factory) -> None:
    controller, rig = rig_factory(activation="always")
    before = rig.command_for(rig.send_state()).effort
    (result,) = rig.set_params(h1=2.0)
    assert result.successful
    assert controller.law.h1 == 2.0
    after = rig.command_for(rig.send_state()).effort
    assert not np.allclose(before, after)

    refusals = {
        "h1": -1.0,
        "h2": math.nan,
        "kd": [100.0, 100.0],
        "torque_limit": [10.0, -1.0, 10.0],
    }
    for name, value in refusals.items():
        (result,) = rig.set_params(**{name: value})
        assert not result.successful and name in result.reason, (name, result.reason)
    assert controller.law.h1 == 2.0 and controller.law.h2 == 1.0
    assert controller.law.kd == (200.0, 150.0, 100.0)
    assert controller.get_parameter("h1").value == 2.0
    np.testing.assert_allclose(rig.command_for(rig.send_state()).effort, after, rtol=1e-12)

    results = rig.set_params(torque_limit=[5.0, 5.0, 5.0], kd=[400.0, 300.0, 200.0])
    assert all(r.successful for r in results)
    stamp = rig.send_state(dq=[1.0, -1.0, 1.0])
    assert max(abs(v) for v in rig.command_for(stamp).effort) <= 5.0
    assert wait_for(lambda: rig.states and rig.states[-1].saturated)


def test_state_timeout_publishes_zero_once(rig_factory) -> None:
    _controller, rig = rig_factory(activation="always", state_timeout=0.2)
    rig.command_for(rig.send_state())
    assert wait_for(lambda: any("timeout" in s.status for s in rig.states), 10.0)
    with rig.lock:
        zero = [c for c in rig.commands if list(c.effort) == [0.0, 0.0, 0.0]]
    assert len(zero) == 1
    # resumes with the next valid state
    assert any(abs(v) > 0 for v in rig.command_for(rig.send_state()).effort)


def test_singular_configuration_is_finite_and_reported(rig_factory) -> None:
    _controller, rig = rig_factory(activation="always")
    stamp = rig.send_state(q=[0.3, 0.0, 0.0], dq=[0.2, 0.3, -0.1])
    cmd = rig.command_for(stamp)
    assert all(math.isfinite(v) for v in cmd.effort)
    assert wait_for(lambda: rig.states and rig.states[-1].damped_pseudoinverse)
    assert "damped" in rig.states[-1].status


@pytest.mark.parametrize(
    "overrides",
    [
        {"kd": [200.0, -150.0, 100.0]},
        {"kd": [200.0, 150.0]},
        {"h1": -0.5},
        {"activation": "sometimes"},
        {"torque_limit": [0.0, 1.0, 1.0]},
        {"state_timeout": 0.0},
    ],
)
def test_bad_start_parameters_raise(ros_context, overrides: dict) -> None:
    with pytest.raises(ParameterConfigError, match=next(iter(overrides))):
        ImpactControllerNode(
            context=ros_context,
            parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
        )


def test_stability_limit_is_reported_and_h1_beyond_it_warned(rig_factory) -> None:
    """h1 beyond the sampled loop's limit is taken (a warning, not a refusal) and the state
    reports the limit and a margin below 1; the limit is the pure function's."""
    from impact_dynamics.linear.sampled_impact import SampledImpactModel
    from impact_dynamics.linear.sampled_stability import stable_h1_limit

    controller, rig = rig_factory(activation="always")
    rig.send_state()
    assert wait_for(lambda: controller._last_q is not None, 10.0)
    model = SampledImpactModel.from_arm(
        ArmModel(),
        Q,
        (1.0, 0.0),
        (200.0, 150.0, 100.0),
        h1=1.0,
        h2=1.0,
        wall_stiffness=1e5,
        period=1e-3,
    )
    expected = stable_h1_limit(model).h1_limit
    warnings: list[str] = []
    logger = controller.get_logger()
    original = logger.warning
    logger.warning = lambda text, *a, **k: (warnings.append(text), original(text, *a, **k))
    try:
        assert all(r.successful for r in rig.set_params(h1=1.05 * expected))
        assert wait_for(lambda: any("beyond the stable limit" in w for w in warnings), 10.0)
    finally:
        logger.warning = original
    assert controller.law.h1 == pytest.approx(1.05 * expected)
    assert controller.h1_stable_limit == pytest.approx(expected, rel=1e-3)
    stamp = rig.send_state()
    assert rig.command_for(stamp) is not None

    def state_for(s: int) -> ImpactControllerState | None:
        with rig.lock:
            return next(
                (m for m in rig.states if m.header.stamp.nanosec + m.header.stamp.sec * 10**9 == s),
                None,
            )

    assert wait_for(lambda: state_for(stamp) is not None, 10.0)
    state = state_for(stamp)
    assert state.h1_stable_limit == pytest.approx(expected, rel=1e-3)
    assert state.stability_margin == pytest.approx(1 / 1.05, rel=1e-3)
