"""Unit tests of the impact control law (no ROS): the closed form against the numpy references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impact_control.law import ContactGate, ImpactControlLaw, check_gains
from impact_dynamics import (
    ArmModel,
    damping_map,
    damping_torque,
    effective_damping,
    effective_mass_free,
    effective_mass_locked,
    operational_inertia,
    split_net_null,
)
from impact_dynamics.law.closed_form_2d import damping_cycle_2d
from impact_dynamics.law.saturation import saturate_net_first

KD = (200.0, 150.0, 100.0)
PAPER_Q = np.radians([60.0, -60.0, -60.0])
BIG = (1e9, 1e9, 1e9)


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel()


def _samples(seed: int = 7, count: int = 25):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.uniform(-2.5, 2.5, 3)
        # keep away from the stretched-out singularity for the exact comparisons
        q[1] = math.copysign(max(abs(q[1]), 0.3), q[1])
        dq = rng.normal(0.0, 1.0, 3)
        angle = rng.uniform(-math.pi, math.pi)
        yield q, dq, (math.cos(angle), math.sin(angle))


def _reference(arm: ArmModel, q, dq, h1, h2, normal):
    """The law from the existing numpy functions of impact_dynamics."""
    kin = arm.kinematics(q)
    op = operational_inertia(kin.J, kin.H_inv)
    split = split_net_null(damping_torque(np.array(KD), dq), kin.J, op.J_H_pinv)
    u = -np.asarray(normal)
    A = damping_map(kin.J, kin.H_inv, np.array(KD), op.J_H_pinv, h1)
    return {
        "net": h1 * split.net,
        "null": h2 * split.null,
        "a_x": effective_damping(A, u),
        "m_free": effective_mass_free(op.M_inv, u),
        "m_locked": effective_mass_locked(op.M, u),
        "J": kin.J,
        "op": op,
    }


@pytest.mark.parametrize(("h1", "h2"), [(1.0, 1.0), (5.0, 0.1), (0.0, 2.0), (0.5, 0.0)])
def test_command_is_h1_net_plus_h2_null(arm: ArmModel, h1: float, h2: float) -> None:
    law = ImpactControlLaw(arm, kd=KD, h1=h1, h2=h2, torque_limit=BIG)
    for q, dq, normal in _samples():
        out = law.compute(q, dq, normal)
        ref = _reference(arm, q, dq, h1, h2, normal)
        scale = 1.0 + float(np.max(np.abs(np.array(KD) * dq)))
        np.testing.assert_allclose(out.tau_net, ref["net"], atol=1e-9 * scale)
        np.testing.assert_allclose(out.tau_null, ref["null"], atol=1e-9 * scale)
        np.testing.assert_allclose(out.tau_command, ref["net"] + ref["null"], atol=1e-9 * scale)
        assert not out.saturation.saturated and not out.damped
        assert out.a_x == pytest.approx(ref["a_x"], rel=1e-9, abs=1e-9)
        assert out.effective_mass == pytest.approx(ref["m_free"], rel=1e-9)
        assert out.effective_mass_locked == pytest.approx(ref["m_locked"], rel=1e-9)
        assert out.condition == pytest.approx(ref["op"].condition, rel=1e-6)


def test_equal_scales_give_plain_joint_damping(arm: ArmModel) -> None:
    for h in (1.0, 0.3, 4.0):
        law = ImpactControlLaw(arm, kd=KD, h1=h, h2=h, torque_limit=BIG)
        for q, dq, normal in _samples(seed=3, count=10):
            out = law.compute(q, dq, normal)
            np.testing.assert_allclose(out.tau_command, -h * np.array(KD) * dq, atol=1e-9)


def test_null_torque_gives_no_tip_acceleration(arm: ArmModel) -> None:
    law = ImpactControlLaw(arm, kd=KD, h1=0.0, h2=1.0, torque_limit=BIG)
    net_law = ImpactControlLaw(arm, kd=KD, h1=1.0, h2=0.0, torque_limit=BIG)
    for q, dq, normal in _samples(seed=11, count=10):
        zero = np.zeros(3)
        null = np.array(law.compute(q, dq, normal).tau_command)
        net = np.array(net_law.compute(q, dq, normal).tau_command)
        J = arm.jacobian(q)
        # from rest (no Coriolis term) the tip acceleration is J θ̈, θ̈ by Pinocchio's aba
        tip_acc_null = J @ arm.forward_dynamics(q, zero, null)
        tip_acc_net = J @ arm.forward_dynamics(q, zero, net)
        assert np.linalg.norm(tip_acc_null) <= 1e-9 * (1.0 + np.linalg.norm(tip_acc_net))
        if np.linalg.norm(net) > 1e-6:
            assert np.linalg.norm(tip_acc_net) > 1e-6


def test_paper_configuration_indices(arm: ArmModel) -> None:
    """At θ = (60°, −60°, −60°), net-only approach at 0.1 m/s toward a wall facing −x."""
    law = ImpactControlLaw(arm, kd=KD, torque_limit=BIG)
    kin = arm.kinematics(PAPER_Q)
    op = operational_inertia(kin.J, kin.H_inv)
    dq = op.J_H_pinv @ np.array([0.1, 0.0])
    out = law.compute(PAPER_Q, dq, (-1.0, 0.0))
    # net-only motion is not net-only torque (K_D is not proportional to H): both parts exist
    np.testing.assert_allclose(np.add(out.tau_net, out.tau_null), -np.array(KD) * dq, atol=1e-9)
    # the net part alone decelerates the tip along the approach, against u = (1, 0)
    tip_acc = kin.J @ arm.forward_dynamics(PAPER_Q, np.zeros(3), np.array(out.tau_net))
    assert tip_acc[0] < 0.0
    assert out.a_x > 0.0 and out.effective_mass > 0.0
    assert out.effective_mass <= out.effective_mass_locked + 1e-12


def test_singular_configuration_uses_damped_inverse(arm: ArmModel) -> None:
    law = ImpactControlLaw(arm, kd=KD, torque_limit=BIG)
    q = np.array([0.4, 0.0, 0.0])  # stretched out: J H^-1 J^T singular
    out = law.compute(q, [0.3, -0.2, 0.5], (-1.0, 0.0))
    assert out.damped
    values = [*out.tau_command, *out.tau_net, *out.tau_null, out.a_x, out.effective_mass]
    assert all(math.isfinite(v) for v in values)
    # the same damping rule through the numpy reference
    kin = arm.kinematics(q)
    op = operational_inertia(kin.J, kin.H_inv, allow_damping=True, max_condition=law.max_condition)
    ref = split_net_null(
        damping_torque(np.array(KD), np.array([0.3, -0.2, 0.5])), kin.J, op.J_H_pinv
    )
    assert op.damped
    np.testing.assert_allclose(out.tau_net, ref.net, rtol=1e-6, atol=1e-6)


def test_closed_form_matches_reference_near_singularity(arm: ArmModel) -> None:
    """Close to (not at) the singularity the undamped closed form still agrees."""
    q = np.array([0.2, 1e-3, -1e-3])
    kin = arm.kinematics(q)
    op = operational_inertia(kin.J, kin.H_inv)
    dq = np.array([0.1, 0.2, -0.3])
    cycle = damping_cycle_2d(kin.J.tolist(), kin.H_inv.tolist(), KD, dq, 1.0, 1.0, (1.0, 0.0))
    ref = split_net_null(damping_torque(np.array(KD), dq), kin.J, op.J_H_pinv)
    assert not cycle.damped
    np.testing.assert_allclose(cycle.net, ref.net, rtol=1e-5, atol=1e-7)


# --- saturation ---------------------------------------------------------------------------
def test_saturation_leaves_feasible_torque_alone() -> None:
    sat = saturate_net_first((1.0, -2.0, 0.5), (0.5, 0.5, -0.5), (10.0, 10.0, 10.0))
    assert not sat.saturated and sat.net_scale == 1.0 and sat.null_scale == 1.0
    assert sat.command == pytest.approx((1.5, -1.5, 0.0))
    assert sat.clamped == (False, False, False)


def test_saturation_cuts_null_before_net() -> None:
    net, null, limits = (8.0, -3.0, 1.0), (4.0, -4.0, 1.0), (12.5, 5.0, 10.0)
    sat = saturate_net_first(net, null, limits)
    assert sat.saturated and sat.net_scale == 1.0
    assert sat.net == net  # the net part is kept whole
    assert 0.0 < sat.null_scale < 1.0
    # the largest null scale: joint 1 (limit 5) binds with -3 - 4 β = -5 -> β = 0.5
    assert sat.null_scale == pytest.approx(0.5)
    assert all(abs(t) <= lim for t, lim in zip(sat.command, limits, strict=True))
    assert sat.clamped == (False, True, False)


def test_saturation_scales_net_only_when_null_is_gone() -> None:
    net, null, limits = (30.0, -10.0, 5.0), (1.0, 1.0, 1.0), (10.0, 10.0, 10.0)
    sat = saturate_net_first(net, null, limits)
    assert sat.null_scale == 0.0 and sat.net_scale == pytest.approx(1.0 / 3.0)
    assert sat.null == (0.0, 0.0, 0.0)
    # direction of the net part kept
    np.testing.assert_allclose(np.array(sat.net) / sat.net_scale, net)
    assert sat.command[0] == pytest.approx(10.0)
    assert sat.clamped == (True, False, False)


def test_saturation_random_cases_respect_limits_and_order() -> None:
    rng = np.random.default_rng(5)
    for _ in range(300):
        net, null = rng.normal(0, 10, 3), rng.normal(0, 10, 3)
        limits = rng.uniform(1.0, 15.0, 3)
        sat = saturate_net_first(tuple(net), tuple(null), tuple(limits))
        cmd = np.array(sat.command)
        assert np.all(np.abs(cmd) <= limits * (1 + 1e-12))
        assert sat.null_scale == 0.0 or sat.net_scale == 1.0  # null goes first
        if sat.saturated:  # nothing was given up that could have been kept
            assert np.any(np.abs(cmd) >= limits * (1 - 1e-9))
            # the scale given up is the largest that fits: a little more breaks a limit
            more = 1e-6
            if sat.net_scale == 1.0:
                bigger = net + (sat.null_scale + more) * null
            else:
                bigger = (sat.net_scale + more) * net
            assert np.any(np.abs(bigger) > limits), (sat.net_scale, sat.null_scale)
        else:
            assert sat.net_scale == 1.0 and sat.null_scale == 1.0
            np.testing.assert_allclose(cmd, net + null, rtol=1e-12)


def test_saturation_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="lengths"):
        saturate_net_first((1.0,), (1.0, 2.0), (1.0, 1.0))
    with pytest.raises(ValueError, match="finite"):
        saturate_net_first((math.nan, 0.0), (0.0, 0.0), (1.0, 1.0))
    with pytest.raises(ValueError, match="limits"):
        saturate_net_first((0.0, 0.0), (0.0, 0.0), (1.0, 0.0))


def test_law_saturates_net_first(arm: ArmModel) -> None:
    kin = arm.kinematics(PAPER_Q)
    op = operational_inertia(kin.J, kin.H_inv)
    null_dir = np.eye(3) - op.J_H_pinv @ kin.J  # null-space velocity projector
    dq = op.J_H_pinv @ np.array([0.5, 0.0]) + null_dir @ np.array([0.0, 2.0, 0.0])
    free = ImpactControlLaw(arm, kd=KD, h1=2.0, h2=3.0, torque_limit=BIG).compute(PAPER_Q, dq)
    peak_net = max(abs(v) for v in free.tau_net)
    peak_command = max(abs(v) for v in free.tau_command)
    assert peak_net < peak_command  # the limit below only binds because of the null part
    limit = 0.5 * (peak_net + peak_command)
    law = ImpactControlLaw(arm, kd=KD, h1=2.0, h2=3.0, torque_limit=(limit,) * 3)
    out = law.compute(PAPER_Q, dq)
    assert out.saturation.saturated and out.saturation.net_scale == 1.0
    np.testing.assert_allclose(out.tau_net, free.tau_net)
    assert max(abs(v) for v in out.tau_command) <= limit + 1e-12


# --- gains and gate ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"h1": -1.0}, "h1"),
        ({"h2": math.nan}, "h2"),
        ({"kd": (1.0, 2.0)}, "kd must have 3"),
        ({"kd": (1.0, -2.0, 3.0)}, "kd must be finite and > 0"),
        ({"torque_limit": (1.0, math.inf, 3.0)}, "torque_limit"),
    ],
)
def test_invalid_gains_change_nothing(arm: ArmModel, kwargs: dict, match: str) -> None:
    law = ImpactControlLaw(arm, kd=KD, h1=2.0, h2=0.5, torque_limit=(10.0, 10.0, 10.0))
    before = (law.kd, law.h1, law.h2, law.torque_limit)
    with pytest.raises(ValueError, match=match):
        law.set_gains(h1=3.0, **kwargs) if "h1" not in kwargs else law.set_gains(**kwargs)
    assert (law.kd, law.h1, law.h2, law.torque_limit) == before
    assert check_gains(3, **kwargs) is not None


def test_contact_gate_on_contact() -> None:
    gate = ContactGate("on_contact", 1.0, 0.05)
    assert not gate.update(gate.in_contact(0.5), 0.0)
    assert gate.update(gate.in_contact(5.0), 0.001)
    assert gate.update(False, 0.03)  # within release_time
    assert not gate.update(False, 0.06)  # released
    assert gate.update(True, 0.07)
    assert not gate.update(False, 0.0)  # stamp went back: simulator reset, start over


def test_contact_gate_always_and_bad_arguments() -> None:
    assert ContactGate("always", 1.0, 0.0).update(False, 0.0)
    with pytest.raises(ValueError, match="activation"):
        ContactGate("sometimes", 1.0, 0.0)
    with pytest.raises(ValueError, match="release_time"):
        ContactGate("always", 1.0, -1.0)
