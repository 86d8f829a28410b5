"""The closed-form planar 3R tip kinematics on floats against Pinocchio (ArmModel)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impact_dynamics import ArmModel, default_urdf_path
from impact_dynamics.model.planar_tip import PlanarTip3R


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel()


def test_link_lengths_come_from_the_urdf(arm: ArmModel) -> None:
    chain = PlanarTip3R.from_arm(arm)
    assert (chain.l1, chain.l2, chain.l3) == pytest.approx((1.0, 1.0, 1.0))


def test_position_and_projected_jacobian_match_pinocchio(arm: ArmModel) -> None:
    chain = PlanarTip3R.from_arm(arm)
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, size=3)
        angle = rng.uniform(-math.pi, math.pi)
        n = np.array([math.cos(angle), math.sin(angle)])
        tip = arm.tip_position(q)
        np.testing.assert_allclose(chain.position(*q.tolist()), tip, rtol=0, atol=1e-12)
        x, y, *jn = chain.position_and_projected_jacobian(*q.tolist(), *n.tolist())
        np.testing.assert_allclose((x, y), tip, rtol=0, atol=1e-12)
        np.testing.assert_allclose(jn, n @ arm.jacobian(q), rtol=0, atol=1e-12)


def test_projected_jacobian_matches_finite_differences(arm: ArmModel) -> None:
    """nᵀ J = ∂(nᵀ p)/∂θ, by central differences of the closed-form position."""
    chain = PlanarTip3R.from_arm(arm)
    q = np.radians([60.0, -60.0, -60.0])
    n = (-0.6, 0.8)
    *_, j1, j2, j3 = chain.position_and_projected_jacobian(*q.tolist(), *n)
    eps = 1e-6
    for i, expected in enumerate((j1, j2, j3)):
        step = np.zeros(3)
        step[i] = eps
        hi, lo = chain.position(*(q + step).tolist()), chain.position(*(q - step).tolist())
        numeric = (n[0] * (hi[0] - lo[0]) + n[1] * (hi[1] - lo[1])) / (2 * eps)
        assert numeric == pytest.approx(expected, abs=1e-8)


def test_rejects_arms_that_are_not_planar_3r(tmp_path) -> None:
    with pytest.raises(ValueError, match="task axes"):
        PlanarTip3R.from_arm(ArmModel(task_axes=(0, 2)))
    urdf = default_urdf_path().read_text()
    tilted = tmp_path / "tilted.urdf"
    tilted.write_text(urdf.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1 0"/>', 1))
    with pytest.raises(ValueError, match="revolute joint about z"):
        PlanarTip3R.from_arm(ArmModel(tilted))
