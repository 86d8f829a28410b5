"""impact_dynamics against an independent closed-form derivation of the paper's planar 3R arm."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impact_dynamics import (
    ArmModel,
    SingularConfigurationError,
    damping_map,
    damping_torque,
    effective_damping,
    effective_mass_free,
    effective_mass_locked,
    operational_inertia,
    scaled_damping_torque,
    split_net_null,
    task_space_damping,
)
from impact_dynamics.law.operational import SINGULAR_CONDITION, damping_lambda2

KD = np.array([200.0, 150.0, 100.0])
PAPER_Q = np.deg2rad([60.0, -60.0, -60.0])

# Table 1, written out independently of the URDF: (mass [kg], centre of mass from the body's
# joint [m], Izz about the centre of mass [kg m²], index of the joint angle sum that orients it).
LINK_LENGTHS = (1.0, 1.0)
BODIES = (
    (12.0, 0.5, 1.0027, 0),
    (12.0, 0.5, 1.0027, 1),
    (11.04, 0.46, 0.78117, 2),
    (0.96, 0.96, 0.00061, 2),  # end-effector: 0.92 m link 3 + half of its 0.08 m
)
TIP_DISTANCE = 1.0


def _e(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def _e_perp(a: float) -> np.ndarray:
    return np.array([-math.sin(a), math.cos(a)])


def closed_form_H_J(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """H = Σ mᵢ J_ciᵀ J_ci + Iᵢ J_ωiᵀ J_ωi and the tip Jacobian, from the planar geometry."""
    alpha = np.cumsum(q)
    H = np.zeros((3, 3))
    for mass, com, izz, k in BODIES:
        Jc = np.zeros((2, 3))
        for col in range(k + 1):
            v = sum((LINK_LENGTHS[j] * _e_perp(alpha[j]) for j in range(col, k)), np.zeros(2))
            Jc[:, col] = v + com * _e_perp(alpha[k])
        Jw = np.array([1.0 if col <= k else 0.0 for col in range(3)])
        H += mass * Jc.T @ Jc + izz * np.outer(Jw, Jw)
    J = np.zeros((2, 3))
    lengths = (*LINK_LENGTHS, TIP_DISTANCE)
    for col in range(3):
        J[:, col] = sum((lengths[j] * _e_perp(alpha[j]) for j in range(col, 3)), np.zeros(2))
    return H, J


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel()


@pytest.fixture(scope="module")
def configurations() -> np.ndarray:
    rng = np.random.default_rng(20261212)
    return rng.uniform(-math.pi, math.pi, size=(25, 3))


def test_mass_matrix_and_jacobian_match_closed_form(arm, configurations):
    for q in configurations:
        H_ref, J_ref = closed_form_H_J(q)
        np.testing.assert_allclose(arm.mass_matrix(q), H_ref, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(arm.jacobian(q), J_ref, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(arm.inverse_mass_matrix(q) @ H_ref, np.eye(3), atol=1e-9)


def test_paper_configuration_puts_tip_at_two_zero(arm):
    np.testing.assert_allclose(arm.tip_position(PAPER_Q), [2.0, 0.0], atol=1e-12)


def test_jacobian_is_derivative_of_tip_position(arm, configurations):
    eps = 1e-6
    for q in configurations[:5]:
        fd = np.column_stack(
            [
                (arm.tip_position(q + eps * e) - arm.tip_position(q - eps * e)) / (2 * eps)
                for e in np.eye(3)
            ]
        )
        np.testing.assert_allclose(arm.jacobian(q), fd, atol=1e-8)


def test_jacobian_derivative_by_finite_difference(arm, configurations):
    rng = np.random.default_rng(7)
    eps = 1e-6
    for q in configurations[:5]:
        dq = rng.normal(size=3)
        fd = (arm.jacobian(q + eps * dq) - arm.jacobian(q - eps * dq)) / (2 * eps)
        np.testing.assert_allclose(arm.jacobian_derivative(q, dq), fd, atol=1e-7)


def test_coriolis_from_lagrangian_of_closed_form_H(arm, configurations):
    """C θ̇ = Ḣ θ̇ − ½ ∂(θ̇ᵀ H θ̇)/∂θ, with H differentiated numerically (closed form)."""
    rng = np.random.default_rng(11)
    eps = 1e-6
    for q in configurations[:5]:
        dq = rng.normal(size=3)
        dH = [
            (closed_form_H_J(q + eps * e)[0] - closed_form_H_J(q - eps * e)[0]) / (2 * eps)
            for e in np.eye(3)
        ]
        H_dot = sum(dH[k] * dq[k] for k in range(3))
        grad = np.array([0.5 * dq @ dH[k] @ dq for k in range(3)])
        np.testing.assert_allclose(arm.nonlinear_torque(q, dq), H_dot @ dq - grad, atol=1e-6)


def test_forward_dynamics_with_tip_force_satisfies_equation_21(arm, configurations):
    rng = np.random.default_rng(3)
    for q in configurations[:5]:
        dq, tau, force = rng.normal(size=3), rng.normal(size=3), rng.normal(size=2) * 50
        ddq = arm.forward_dynamics(q, dq, tau, force)
        H, J = closed_form_H_J(q)
        lhs = H @ ddq + arm.nonlinear_torque(q, dq)
        np.testing.assert_allclose(lhs, tau + J.T @ force, atol=1e-8)


def _operational(arm, q):
    k = arm.kinematics(q)
    return k, operational_inertia(k.J, k.H_inv)


def test_pseudoinverse_is_a_right_inverse_and_inertia_weighted(arm, configurations):
    for q in configurations:
        k, oi = _operational(arm, q)
        if oi.condition > 1e6:
            continue
        np.testing.assert_allclose(k.J @ oi.J_H_pinv, np.eye(2), atol=1e-9)
        # Inertia-weighted minimum norm: J_H⁺ = H⁻¹ Jᵀ (J H⁻¹ Jᵀ)⁻¹, independent of M's code path.
        ref = k.H_inv @ k.J.T @ np.linalg.solve(k.J @ k.H_inv @ k.J.T, np.eye(2))
        np.testing.assert_allclose(oi.J_H_pinv, ref, rtol=1e-8, atol=1e-10)


def test_null_torque_gives_no_tip_acceleration_and_parts_add_up(arm, configurations):
    rng = np.random.default_rng(5)
    for q in configurations:
        k, oi = _operational(arm, q)
        if oi.condition > 1e6:
            continue
        tau = rng.normal(size=3) * 100
        split = split_net_null(tau, k.J, oi.J_H_pinv)
        np.testing.assert_allclose(k.J @ k.H_inv @ split.null, 0.0, atol=1e-9)
        np.testing.assert_allclose(split.total, tau, atol=1e-12)
        # The net part reproduces the whole tip acceleration of τ.
        np.testing.assert_allclose(k.J @ k.H_inv @ split.net, k.J @ k.H_inv @ tau, atol=1e-9)


def test_scaled_damping_torque_equations_16_to_20(arm):
    k, oi = _operational(arm, PAPER_Q)
    dq = np.array([0.3, -0.2, 0.5])
    equal = scaled_damping_torque(KD, dq, k.J, oi.J_H_pinv, 1.7, 1.7)
    np.testing.assert_allclose(equal.total, 1.7 * -KD * dq, atol=1e-10)
    base = split_net_null(damping_torque(KD, dq), k.J, oi.J_H_pinv)
    scaled = scaled_damping_torque(KD, dq, k.J, oi.J_H_pinv, 3.0, 0.1)
    np.testing.assert_allclose(scaled.total, 3.0 * base.net + 0.1 * base.null, atol=1e-10)
    np.testing.assert_allclose(damping_torque(np.diag(KD), dq), -KD * dq)


def test_task_space_damping_is_spd_and_equals_M_A(arm, configurations):
    for q in configurations:
        k, oi = _operational(arm, q)
        if oi.condition > 1e6:
            continue
        D = task_space_damping(KD, oi.J_H_pinv)
        A = damping_map(k.J, k.H_inv, KD, oi.J_H_pinv)
        np.testing.assert_allclose(D, D.T, atol=1e-9 * np.abs(D).max())
        assert np.linalg.eigvalsh(D).min() >= -1e-9 * np.abs(D).max()
        np.testing.assert_allclose(oi.M @ A, D, rtol=1e-8, atol=1e-8 * np.abs(D).max())
        np.testing.assert_allclose(damping_map(k.J, k.H_inv, KD, oi.J_H_pinv, 2.5), 2.5 * A)


def test_net_damping_decelerates_tip_at_rate_A(arm):
    """Under net-only motion θ̇ = J_H⁺ ẋ the damping torque gives ẍ = −A ẋ (eqs. 30–34)."""
    k, oi = _operational(arm, PAPER_Q)
    xdot = np.array([0.1, 0.02])
    dq = oi.J_H_pinv @ xdot
    tau = scaled_damping_torque(KD, dq, k.J, oi.J_H_pinv, 1.0, 0.0).total
    A = damping_map(k.J, k.H_inv, KD, oi.J_H_pinv)
    np.testing.assert_allclose(k.J @ k.H_inv @ tau, -A @ xdot, atol=1e-10)
    assert effective_damping(A, np.array([1.0, 0.0])) > 0


def test_effective_masses(arm, configurations):
    rng = np.random.default_rng(9)
    for q in configurations:
        _, oi = _operational(arm, q)
        if oi.condition > 1e6:
            continue
        u = rng.normal(size=2)
        free, locked = effective_mass_free(oi.M_inv, u), effective_mass_locked(oi.M, u)
        assert 0 < free <= locked * (1 + 1e-12)
        # Along an eigenvector of M both definitions agree.
        w, v = np.linalg.eigh(oi.M)
        assert effective_mass_free(oi.M_inv, v[:, 0]) == pytest.approx(w[0], rel=1e-9)
        assert effective_mass_locked(oi.M, v[:, 0]) == pytest.approx(w[0], rel=1e-9)


def test_singular_configuration_raises_or_damps(arm):
    k = arm.kinematics(np.zeros(3))  # arm stretched out: J has rank 1
    with pytest.raises(SingularConfigurationError, match="singular"):
        operational_inertia(k.J, k.H_inv)
    damped = operational_inertia(k.J, k.H_inv, allow_damping=True)
    assert damped.damped and np.all(np.isfinite(damped.M)) and np.all(np.isfinite(damped.J_H_pinv))
    # the damping rule: (M⁻¹ + λ² I)⁻¹ with λ² = λ_max / max_condition
    lam_max = float(np.linalg.eigvalsh(damped.M_inv)[-1])
    expected = np.linalg.inv(damped.M_inv + lam_max / SINGULAR_CONDITION * np.eye(2))
    np.testing.assert_allclose(damped.M, expected, rtol=1e-12)
    assert damping_lambda2(0.0, 1e4) == pytest.approx(1e-4)  # M⁻¹ = 0: still invertible


def test_bad_inputs_raise_value_error(arm):
    with pytest.raises(ValueError, match="3 joint values"):
        arm.mass_matrix(np.zeros(2))
    with pytest.raises(ValueError, match="non-zero"):
        effective_mass_free(np.eye(2), np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        operational_inertia(np.full((2, 3), np.nan), np.eye(3))
    with pytest.raises(ValueError, match="frame"):
        ArmModel(tip_frame="no_such_frame")
