"""Fault injection, numerical edges: singular arm, grazing contact, very stiff and very soft walls.

The pure :class:`~impact_sim.stepper.Stepper` is used where the node adds nothing (accuracy
against :func:`impact_sim.accuracy.reference_impact`, DOP853); the nodes, in this process with
the simulator in lockstep, where messages matter: every float of every published message is
checked finite. Counts and values are asserted, never durations.
"""

from __future__ import annotations

import math
import re
import threading

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from impact_common.params import ParameterConfigError
from impact_common.testing import wait_for
from impact_dynamics import ArmModel
from impact_interfaces.msg import ContactState, ImpactControllerState
from impact_interfaces.srv import ResetSimulation
from impact_sim.accuracy import reference_impact, simulated_impact
from impact_sim.contact import Wall, check_substep
from impact_sim.reset import net_motion_velocity, validate_reset
from impact_sim.simulator_node import SimulatorNode
from impact_sim.stepper import Stepper

NAMES = ["joint1", "joint2", "joint3"]
PAPER_Q = np.radians([60.0, -60.0, -60.0])  # tip at (2, 0), on the default wall
STRETCHED_Q = np.array([math.pi / 2, 0.0, 0.0])  # θ2 = θ3 = 0, tip at (0, 3), clear of the wall
STRETCHED_DQ = [0.2, 0.3, -0.4]
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
STEPS = 40  # lockstep states watched after each reset
# DOP853 tolerances: far below the 0.5 % asserted (the defaults, 1e-12, crawl at K_e = 1e7)
REFERENCE_TOL = {"rtol": 1e-10, "atol": 1e-13}


def stamp_ns(msg: object) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


#: Fields whose definition gives a non-finite value a meaning (REP 117), and which it may be:
#: an instant that did not happen in the step (NaN), a limit not known yet (NaN) or none (+inf).
NONE_VALUES = {
    "contact_onset_time": "nan",
    "separation_time": "nan",
    "h1_stable_limit": "nan or +inf",
    "stability_margin": "nan or +inf",
}


def _documented_none(name: str, value: float) -> bool:
    """True when ``value`` is the documented "none" of field ``name``."""
    allowed = NONE_VALUES.get(name, "")
    return (math.isnan(value) and "nan" in allowed) or (value == math.inf and "+inf" in allowed)


def non_finite_fields(msg: object, prefix: str = "") -> list[str]:
    """Dotted names of every float (or float array element) of ``msg`` that is not finite,
    but for a field's documented "none" (:data:`NONE_VALUES`)."""
    bad = []
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        path = f"{prefix}{name}"
        if hasattr(value, "get_fields_and_field_types"):
            bad += non_finite_fields(value, path + ".")
        elif isinstance(value, float):
            if not math.isfinite(value) and not _documented_none(name, value):
                bad.append(path)
        elif hasattr(value, "__len__") and not isinstance(value, (str, bytes)):
            bad += [f"{path}[{i}]" for i, v in enumerate(value) if isinstance(v, float) and
                    not math.isfinite(v)]  # fmt: skip
    return bad


class Probe(Node):
    """Keeps every message of the loop's topics and resets the simulator."""

    def __init__(self, context: object) -> None:
        super().__init__("numerics_probe", context=context)
        self.lock = threading.Lock()
        self.messages: dict[str, list] = {}
        for msg_type, topic in (
            (JointState, "/joint_states"),
            (JointState, "/joint_commands"),
            (ContactState, "/impact_sim/contact"),
            (ImpactControllerState, "/impact_controller/state"),
        ):
            self.messages[topic] = []
            self.create_subscription(msg_type, topic, self._store(topic), QOS)
        self.reset_client = self.create_client(ResetSimulation, "/impact_sim/reset")

    def _store(self, topic: str):
        def store(msg: object) -> None:
            with self.lock:
                self.messages[topic].append(msg)

        return store

    def since(self, topic: str, start_ns: int) -> list:
        with self.lock:
            return [m for m in self.messages[topic] if stamp_ns(m) >= start_ns]

    def reset(self, q, dq=None, speed: float = 0.0) -> ResetSimulation.Response:
        request = ResetSimulation.Request()
        request.state.name = NAMES
        request.state.position = [float(v) for v in q]
        if dq is not None:
            request.state.velocity = [float(v) for v in dq]
        request.approach_speed = float(speed)
        future = self.reset_client.call_async(request)
        assert wait_for(future.done, 20.0), "reset did not answer"
        return future.result()

    def run(self, q, dq) -> dict[str, list]:
        """Reset at (q, dq) and return STEPS lockstep states' worth of every topic."""
        response = self.reset(q, dq)
        assert response.success, response.message
        start = stamp_ns(response)
        end = start + STEPS * 1_000_000
        assert wait_for(
            lambda: any(stamp_ns(m) >= end for m in self.since("/impact_controller/state", start)),
            60.0,
        ), "the loop did not advance"
        return {
            topic: [m for m in self.since(topic, start) if stamp_ns(m) <= end]
            for topic in self.messages
        }


@pytest.fixture
def loop(lockstep_rig):  # per test: a lockstep loop spinning in the background slows the rest
    with lockstep_rig(Probe) as (_controller, sim, probe, _executor):
        yield sim, probe


def assert_all_finite(window: dict[str, list]) -> None:
    for topic, messages in window.items():
        assert messages, f"nothing on {topic}"
        for msg in messages:
            assert not non_finite_fields(msg), (topic, non_finite_fields(msg))


# --- (1) singular configuration: the arm stretched out ---------------------------------------
def test_stretched_arm_controller_damps_and_stays_finite(loop):
    sim, probe = loop
    window = probe.run(STRETCHED_Q, STRETCHED_DQ)
    assert_all_finite(window)
    states = window["/impact_controller/state"]
    first = states[0]
    assert list(window["/joint_states"][0].position) == STRETCHED_Q.tolist()
    assert first.damped_pseudoinverse, first.status
    assert "damped" in first.status
    # the damping torque is applied (not zeroed out) and finite
    assert any(abs(v) > 0 for v in first.tau_command)
    assert not any(c.diverged for c in window["/impact_sim/contact"])
    assert sim.stepper.status == "ok"


def test_stretched_arm_refuses_an_approach_speed_reset_and_changes_nothing(loop):
    sim, probe = loop

    def at_stretched() -> int:  # states published exactly at the reset q (only a reset does)
        with probe.lock:
            return sum(list(m.position) == STRETCHED_Q.tolist() for m in
                       probe.messages["/joint_states"])  # fmt: skip

    before = at_stretched()
    wall = sim.stepper.wall
    response = probe.reset(STRETCHED_Q, speed=0.1)
    assert not response.success
    assert "approach velocity" in response.message and "singular" in response.message
    print(response.message)
    now = sim.stamp_ns
    assert wait_for(lambda: probe.since("/joint_states", now + 5_000_000), 20.0)
    assert at_stretched() == before  # no state was set
    assert sim.stepper.wall == wall and not sim.stepper.diverged


def test_stepper_at_the_singularity_stays_finite():
    arm = ArmModel()
    wall = Wall((2.0, 0.0), (-1.0, 0.0))
    with pytest.raises(ValueError, match="singular"):
        net_motion_velocity(arm, STRETCHED_Q, 0.1, wall)
    q, dq = validate_reset(arm, wall, STRETCHED_Q, np.array(STRETCHED_DQ), 0.0)
    stepper = Stepper(arm, wall)
    stepper.set_state(q, dq)
    for _ in range(200):
        stepper.step(np.zeros(3))
        assert np.all(np.isfinite(stepper.q)) and np.all(np.isfinite(stepper.dq))
    assert not stepper.diverged
    # exactly stretched with zero speed: still fine
    stepper.set_state(STRETCHED_Q, np.zeros(3))
    stepper.step(np.zeros(3))
    assert np.array_equal(stepper.q, STRETCHED_Q)


# --- (2) grazing contact: tip moving along the wall while touching it ------------------------
def _tangent_dq(arm: ArmModel, q: np.ndarray, speed: float) -> np.ndarray:
    J = arm.jacobian(q)
    return np.linalg.pinv(J) @ np.array([0.0, speed])  # tip velocity along the surface only


def _check_reading_consistent(wall: Wall, r) -> None:
    values = (*r.tip, *r.tip_velocity, r.penetration, r.normal_velocity, r.normal_force, *r.force)
    assert all(math.isfinite(v) for v in values)
    assert r.in_contact == (r.penetration > 0)
    if r.in_contact:
        assert r.normal_force == pytest.approx(wall.stiffness * r.penetration, rel=1e-12)
    else:
        assert r.normal_force == 0.0
    assert r.force == (r.normal_force * wall.normal[0], r.normal_force * wall.normal[1])


@pytest.mark.parametrize("speed", [0.1, -0.1, 1e-9])
def test_grazing_contact_stepper_consistent(speed):
    arm = ArmModel()
    wall = Wall((2.0, 0.0), (-1.0, 0.0))
    dq = _tangent_dq(arm, PAPER_Q, speed)
    stepper = Stepper(arm, wall)
    stepper.set_state(PAPER_Q, dq)
    r = stepper.reading()
    assert abs(r.penetration) < 1e-12 and abs(r.normal_velocity) < 1e-12
    for _ in range(100):
        stepper.step(np.zeros(3))
        _check_reading_consistent(wall, stepper.reading())
    assert not stepper.diverged


def test_grazing_contact_published_flags_consistent(loop):
    sim, probe = loop
    arm = sim.stepper.arm
    window = probe.run(PAPER_Q, _tangent_dq(arm, PAPER_Q, 0.1))
    assert_all_finite(window)
    contacts = window["/impact_sim/contact"]
    assert abs(contacts[0].penetration) < 1e-12 and abs(contacts[0].normal_velocity) < 1e-12
    for c in contacts:
        assert c.in_contact == (c.penetration > 0), c
        assert (c.normal_force > 0) == c.in_contact, c
        if c.in_contact:
            assert c.normal_force == pytest.approx(c.wall_stiffness * c.penetration, rel=1e-12)
        assert not c.diverged


# --- (3) very stiff and very soft walls --------------------------------------------------------
@pytest.mark.parametrize(("stiffness", "t_end"), [(1e7, 0.005), (1e2, 0.45)])
def test_stiff_and_soft_walls_accepted_and_accurate(stiffness, t_end):
    arm = ArmModel()
    wall = Wall((2.0, 0.0), (-1.0, 0.0), stiffness=stiffness)
    kin = arm.kinematics(PAPER_Q)
    from impact_dynamics import inverse_task_mass

    inverse_mass = float(np.linalg.eigvalsh(inverse_task_mass(kin.J, kin.H_inv))[-1])
    check_substep(wall, inverse_mass, 1e-4, 1e-3)  # the default substep is accepted
    dq = net_motion_velocity(arm, PAPER_Q, 0.1, wall)
    ref = reference_impact(arm, wall, PAPER_Q, dq, t_end=t_end, **REFERENCE_TOL)
    sim = simulated_impact(arm, wall, PAPER_Q, dq, substep=1e-4, t_end=t_end)
    error = sim.peak_penetration / ref.peak_penetration - 1
    print(f"K_e = {stiffness:g}: peak {sim.peak_penetration:.6g} m, reference "
          f"{ref.peak_penetration:.6g} m, error {error:.2e}")  # fmt: skip
    assert abs(error) <= 0.005


def _node_error(context, **params) -> str | None:
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    try:
        node = SimulatorNode(context=context, parameter_overrides=overrides)
    except ParameterConfigError as exc:
        return str(exc)
    node.destroy_node()
    return None


def test_too_stiff_wall_refused_with_a_stable_substep_then_accepted(ros_context):
    # Stiff walls accepted at the default substep by the node too
    assert _node_error(ros_context, mode="lockstep", wall_stiffness=1e7) is None
    assert _node_error(ros_context, mode="lockstep", wall_stiffness=1e2) is None
    message = _node_error(ros_context, mode="lockstep", wall_stiffness=1e9)
    assert message is not None and "too large" in message, message
    print(message)
    match = re.search(r"use substep ([0-9.e+-]+) \((\d+) per publish period\)", message)
    assert match, message
    substep = float(match.group(1))
    assert substep < 1e-4
    assert 1e-3 / substep == pytest.approx(int(match.group(2)), rel=1e-12)
    # The substep exactly as printed must divide the 1 ms period and be accepted.
    assert _node_error(ros_context, mode="lockstep", wall_stiffness=1e9, substep=substep) is None
    # ...and be accurate there
    arm = ArmModel()
    wall = Wall((2.0, 0.0), (-1.0, 0.0), stiffness=1e9)
    dq = net_motion_velocity(arm, PAPER_Q, 0.1, wall)
    ref = reference_impact(arm, wall, PAPER_Q, dq, t_end=0.002, **REFERENCE_TOL)
    sim = simulated_impact(arm, wall, PAPER_Q, dq, substep=substep, t_end=0.002)
    error = sim.peak_penetration / ref.peak_penetration - 1
    print(f"K_e = 1e9 at substep {substep:.4g}: error {error:.2e}")
    assert abs(error) <= 0.005
