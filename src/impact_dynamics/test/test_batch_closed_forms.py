"""The batch closed forms (many configurations per numpy pass) against their references, no ROS.

The planar chain's H, J and tip against Pinocchio; the batch inverse kinematics against
:meth:`PlanarChain.inverse` and Pinocchio's forward kinematics; the batch eq. 35 against
:func:`predict_impact`; the batch indices
and :func:`configuration_indices` against the single-matrix functions on Pinocchio's H⁻¹.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from impact_dynamics import ArmModel, ImpactConditions, PlanarChain, paper, predict_impact
from impact_dynamics.measures.impact_1d import peak_penetration_batch
from impact_dynamics.measures.indices import configuration_indices, indices_batch

KD = np.asarray(paper.KD)
KE = paper.WALL_STIFFNESS
V0 = paper.APPROACH_SPEED


def test_closed_form_chain_matches_pinocchio(arm: ArmModel) -> None:
    dyn = PlanarChain.from_arm(arm)
    q = np.random.default_rng(3).uniform(-math.pi, math.pi, (40, 3))
    H, J, tip = dyn.kinematics_batch(q)
    for i in range(q.shape[0]):
        kin = arm.kinematics(q[i])
        np.testing.assert_allclose(H[i], kin.H, atol=1e-12)
        np.testing.assert_allclose(J[i], kin.J, atol=1e-12)
        np.testing.assert_allclose(tip[i], kin.tip, atol=1e-12)


def test_batch_inverse_kinematics_matches_the_single_one(arm: ArmModel) -> None:
    geometry = PlanarChain.from_arm(arm)
    point = np.array([1.3, -0.7])
    lo, hi = geometry.link_angle_range(point)[0]
    phi = np.linspace(lo + 1e-3, hi - 1e-3, 50)
    for branch in (1, -1):
        q, ok = geometry.inverse_batch(point, phi, np.full(phi.size, branch))
        assert ok.all()
        for k in range(phi.size):
            np.testing.assert_allclose(q[k], geometry.inverse(point, phi[k], branch), atol=1e-12)
            np.testing.assert_allclose(arm.tip_position(q[k]), point, atol=1e-12)
    _, ok = geometry.inverse_batch(point, np.array([lo - 0.3]), np.array([1]))
    assert not ok[0]


@pytest.mark.parametrize(
    ("a", "c"), [(0.0, 1e4), (50.0, 1e4), (199.0, 1e4), (200.0, 1e4), (201.0, 1e4), (900.0, 1e4)]
)
def test_batch_peak_penetration_matches_predict_impact(a: float, c: float) -> None:
    batch = peak_penetration_batch(np.array([a]), np.array([c]), 0.3)[0]
    assert batch == pytest.approx(predict_impact(a, c, 0.3).peak_penetration, rel=1e-10)


def test_batch_indices_match_single_configuration_functions(arm: ArmModel, reference) -> None:
    rng = np.random.default_rng(11)
    q = rng.uniform(-2.5, 2.5, (30, 3))
    q[:, 1] = np.copysign(np.maximum(np.abs(q[:, 1]), 0.3), q[:, 1])
    u = np.array([math.cos(0.7), math.sin(0.7)])
    H = np.stack([arm.mass_matrix(x) for x in q])
    J = np.stack([arm.jacobian(x) for x in q])
    ind = indices_batch(H, J, u, KD, ImpactConditions(1.7, KE, V0))
    for i, x in enumerate(q):
        kin = arm.kinematics(x)
        ref = reference(kin, u, KD, h1=1.7, wall_stiffness=KE)
        op = ref.op
        one = configuration_indices(kin.H, kin.J, u, KD, ImpactConditions(1.7, KE))
        for name in ("a_x", "c_x", "effective_mass", "effective_mass_locked", "k_x_over_m_x"):
            expected = getattr(ref, name)
            assert getattr(ind, name)[i] == pytest.approx(expected, rel=1e-9), name
            assert getattr(one, name) == pytest.approx(expected, rel=1e-9), name
        np.testing.assert_allclose(one.operational.J_H_pinv, op.J_H_pinv, rtol=1e-9, atol=1e-12)
        pen = predict_impact(max(ref.a_x, 0.0), ref.c_x, V0).peak_penetration
        assert ind.peak_penetration[i] == pytest.approx(pen, rel=1e-8)
        assert ind.condition[i] == pytest.approx(op.condition, rel=1e-6)
