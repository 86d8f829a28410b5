"""The 1-D impact closed forms against numerical integration; planar IK round trips."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from impact_dynamics import ArmModel, PlanarChain, UnreachableError, predict_impact


def _integrate(a: float, c: float, v0: float, t_end: float):
    def rhs(_t, y):
        return [y[1], -a * y[1] - c * y[0]]

    def back_to_wall(_t, y):
        return y[0]

    back_to_wall.terminal = True
    back_to_wall.direction = -1

    def at_peak(_t, y):
        return y[1]

    at_peak.direction = -1
    return solve_ivp(
        rhs,
        (0.0, t_end),
        [0.0, v0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-15,
        events=[at_peak, back_to_wall],
        dense_output=True,
    )


@pytest.mark.parametrize(
    ("a", "c", "regime"),
    [
        (0.0, 2.2e4, "underdamped"),
        (66.0, 2.24e4, "underdamped"),
        (2.0 * math.sqrt(2.24e4), 2.24e4, "critical"),
        (900.0, 2.24e4, "overdamped"),
    ],
)
def test_closed_form_matches_integration(a, c, regime):
    v0 = 0.1
    pred = predict_impact(a, c, v0)
    assert pred.regime == regime
    # Long enough to separate when under-damped; short enough that over-damped decay stays
    # far above round-off (x > 1e-6 x_peak), so a crossing would be real.
    sol = _integrate(a, c, v0, 0.2)
    t_peak = sol.t_events[0][0]
    x_peak = sol.sol(t_peak)[0]
    assert pred.time_to_peak == pytest.approx(t_peak, rel=1e-7)
    assert pred.peak_penetration == pytest.approx(x_peak, rel=1e-9)
    if regime == "underdamped":
        assert pred.separation_time == pytest.approx(sol.t_events[1][0], rel=1e-7)
    else:
        assert math.isinf(pred.separation_time)
        assert len(sol.t_events[1]) == 0  # never back at the wall
    assert pred.peak_force(1e5) == pytest.approx(1e5 * x_peak, rel=1e-9)


def test_undamped_peak_is_v0_over_omega():
    pred = predict_impact(0.0, 1e5 / 4.0, 0.2)
    assert pred.peak_penetration == pytest.approx(0.2 * math.sqrt(4.0 / 1e5), rel=1e-12)


def test_more_damping_less_penetration():
    peaks = [predict_impact(a, 2e4, 0.1).peak_penetration for a in (0, 10, 50, 200, 1000)]
    assert all(p1 > p2 for p1, p2 in itertools.pairwise(peaks))


@pytest.mark.parametrize(
    "args", [(-1.0, 1e4, 0.1), (1.0, 0.0, 0.1), (1.0, 1e4, -0.1), (math.nan, 1e4, 0.1)]
)
def test_bad_1d_inputs_raise(args):
    with pytest.raises(ValueError):
        predict_impact(*args)


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel()


def test_geometry_read_from_urdf(arm):
    assert PlanarChain.from_arm(arm).lengths == pytest.approx((1.0, 1.0, 1.0))


@pytest.mark.parametrize("branch", [1, -1])
def test_ik_round_trips_through_pinocchio_fk(arm, branch):
    ik = PlanarChain.from_arm(arm)
    rng = np.random.default_rng(42)
    done = 0
    while done < 30:
        point = rng.uniform(-2.5, 2.5, size=2)
        try:
            intervals = ik.link_angle_range(point)
        except UnreachableError:
            continue
        lo, hi = intervals[rng.integers(len(intervals))]
        phi = rng.uniform(lo, hi)
        q = ik.inverse(point, phi, branch)
        np.testing.assert_allclose(arm.tip_position(q), point, atol=1e-9)
        assert math.remainder(q.sum() - phi, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        assert branch * q[1] >= -1e-12
        done += 1


def test_paper_configuration_is_on_the_elbow_up_branch():
    q = PlanarChain.from_lengths().inverse(np.array([2.0, 0.0]), math.radians(-60.0), -1)
    np.testing.assert_allclose(np.rad2deg(q), [60.0, -60.0, -60.0], atol=1e-9)


def test_link_angle_range_bounds_are_tight():
    ik = PlanarChain.from_lengths()
    point = np.array([2.0, 0.5])
    (lo, hi), *_ = ik.link_angle_range(point)
    ik.inverse(point, lo + 1e-9, 1)
    ik.inverse(point, hi - 1e-9, 1)
    with pytest.raises(UnreachableError):
        ik.inverse(point, lo - 1e-3, 1)
    with pytest.raises(UnreachableError):
        ik.inverse(point, hi + 1e-3, 1)


def test_unreachable_and_bad_inputs_raise():
    ik = PlanarChain.from_lengths()
    with pytest.raises(UnreachableError, match="out of reach"):
        ik.link_angle_range(np.array([3.5, 0.0]))
    with pytest.raises(UnreachableError):
        ik.inverse(np.array([3.5, 0.0]), 0.0, 1)
    with pytest.raises(ValueError, match="branch"):
        ik.inverse(np.array([1.0, 0.0]), 0.0, 0)
    with pytest.raises(ValueError, match="finite"):
        ik.inverse(np.array([math.nan, 0.0]), 0.0, 1)


def test_3r_inverse_kinematics_needs_three_joints():
    with pytest.raises(ValueError, match="3 joints"):
        PlanarChain.from_lengths((1.0, 1.0, 0.5, 0.5)).inverse(np.array([1.0, 0.0]), 0.0, 1)
