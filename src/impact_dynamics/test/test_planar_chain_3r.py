"""The planar chain's 3R tip kinematics on floats against Pinocchio (ArmModel), and the
predicate that picks that fast path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impact_dynamics import ArmModel, default_urdf_path
from impact_dynamics.model.planar_chain import PlanarChain, planar_3r, planar_chain_mismatch
from impact_dynamics.model.robots import load_robot


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel()


def test_link_lengths_come_from_the_urdf(arm: ArmModel) -> None:
    chain = PlanarChain.from_arm(arm)
    assert chain.lengths == pytest.approx((1.0, 1.0, 1.0))


def test_position_and_projected_jacobian_match_pinocchio(arm: ArmModel) -> None:
    chain = PlanarChain.from_arm(arm)
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, size=3)
        angle = rng.uniform(-math.pi, math.pi)
        n = np.array([math.cos(angle), math.sin(angle)])
        tip = arm.tip_position(q)
        np.testing.assert_allclose(chain.tip_3r(*q.tolist()), tip, rtol=0, atol=1e-12)
        x, y, *jn = chain.tip_and_projected_jacobian_3r(*q.tolist(), *n.tolist())
        np.testing.assert_allclose((x, y), tip, rtol=0, atol=1e-12)
        np.testing.assert_allclose(jn, n @ arm.jacobian(q), rtol=0, atol=1e-12)


def test_projected_jacobian_matches_finite_differences(arm: ArmModel) -> None:
    """nᵀ J = ∂(nᵀ p)/∂θ, by central differences of the closed-form position."""
    chain = PlanarChain.from_arm(arm)
    q = np.radians([60.0, -60.0, -60.0])
    n = (-0.6, 0.8)
    *_, j1, j2, j3 = chain.tip_and_projected_jacobian_3r(*q.tolist(), *n)
    eps = 1e-6
    for i, expected in enumerate((j1, j2, j3)):
        step = np.zeros(3)
        step[i] = eps
        hi, lo = chain.tip_3r(*(q + step).tolist()), chain.tip_3r(*(q - step).tolist())
        numeric = (n[0] * (hi[0] - lo[0]) + n[1] * (hi[1] - lo[1])) / (2 * eps)
        assert numeric == pytest.approx(expected, abs=1e-8)


def test_rejects_arms_that_are_not_planar_chains(tmp_path) -> None:
    spatial = ArmModel(task_axes=(0, 2))
    assert "task axes" in str(planar_chain_mismatch(spatial))
    with pytest.raises(ValueError, match="task axes"):
        PlanarChain.from_arm(spatial)
    urdf = default_urdf_path().read_text()
    tilted = tmp_path / "tilted.urdf"
    tilted.write_text(urdf.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1 0"/>', 1))
    assert "revolute joint about z" in str(planar_chain_mismatch(ArmModel(tilted)))
    with pytest.raises(ValueError, match="revolute joint about z"):
        PlanarChain.from_arm(ArmModel(tilted))
    assert planar_chain_mismatch(ArmModel()) is None


def test_the_3r_fast_path_is_chosen_by_d_n_and_the_geometry() -> None:
    """The paper arm (d = 2, n = 3) has the 3R closed forms; the planar 4R (a planar chain,
    n = 4) and the Panda (d = 3) have none."""
    paper_3r = planar_3r(ArmModel())
    assert paper_3r is not None and paper_3r.lengths == pytest.approx((1.0, 1.0, 1.0))
    planar_4r = load_robot("planar_4r").arm
    assert planar_chain_mismatch(planar_4r) is None and planar_3r(planar_4r) is None
    assert planar_3r(load_robot("panda").arm) is None
