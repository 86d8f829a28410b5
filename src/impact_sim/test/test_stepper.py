"""Pure tests of the wall models, the RK4 stepper and reset validation (no ROS)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impact_dynamics import ArmModel, effective_mass_free, operational_inertia
from impact_sim.accuracy import reference_impact, simulated_impact
from impact_sim.contact import Wall
from impact_sim.reset import net_motion_velocity, validate_reset
from impact_sim.stepper import DivergenceError, Stepper, substeps_per_period

PAPER_Q = np.radians([60.0, -60.0, -60.0])


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel()


@pytest.fixture
def wall() -> Wall:
    return Wall((2.0, 0.0), (-1.0, 0.0))


# --- wall ----------------------------------------------------------------------------------
def test_wall_normalises_and_measures_penetration() -> None:
    wall = Wall((2.0, 0.0), (-3.0, 0.0))
    assert wall.normal == (-1.0, 0.0)
    assert wall.penetration((2.001, 0.5)) == pytest.approx(0.001)
    assert wall.penetration((1.9, 0.0)) == pytest.approx(-0.1)
    assert wall.penetration_rate((0.2, 0.0)) == pytest.approx(0.2)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"normal": (0.0, 0.0)},
        {"normal": (math.nan, 1.0)},
        {"point": (math.inf, 0.0)},
        {"stiffness": -1.0},
        {"stiffness": 0.0},
        {"model": "rubber"},
        {"damping": -1.0},
        {"hunt_crossley_damping": math.nan},
    ],
)
def test_wall_rejects_bad_values(kwargs: dict) -> None:
    args = {"point": (2.0, 0.0), "normal": (-1.0, 0.0), **kwargs}
    with pytest.raises(ValueError):
        Wall(**args)


def test_contact_models_are_unilateral() -> None:
    ideal = Wall((0, 0), (1, 0), stiffness=1e5)
    assert ideal.force(-1e-3) == 0.0
    assert ideal.force(1e-3) == pytest.approx(100.0)
    kv = Wall((0, 0), (1, 0), stiffness=1e5, model="kelvin_voigt", damping=1e3)
    assert kv.force(1e-3, 0.05) == pytest.approx(150.0)
    assert kv.force(1e-3, -1.0) == 0.0  # a damper leaving fast would pull: clipped
    assert kv.force(-1e-3, 1.0) == 0.0
    hc = Wall((0, 0), (1, 0), stiffness=1e5, model="hunt_crossley", hunt_crossley_damping=2.0)
    assert hc.force(1e-3, 0.25) == pytest.approx(150.0)
    assert hc.force(1e-3, -1.0) == 0.0


def test_substeps_must_divide_the_period() -> None:
    assert substeps_per_period(1e-3, 1e-4) == 10
    assert substeps_per_period(1e-3, 1e-3) == 1
    for period, substep in [(1e-3, 3e-4), (1e-3, 2e-3), (0.0, 1e-4), (1e-3, -1.0)]:
        with pytest.raises(ValueError):
            substeps_per_period(period, substep)


# --- dynamics ------------------------------------------------------------------------------
def test_acceleration_matches_arm_forward_dynamics_in_contact(arm: ArmModel) -> None:
    """The stepper's fast path equals ArmModel.forward_dynamics with Jᵀ F (eq. 21)."""
    wall = Wall((2.0, 0.0), (-1.0, 0.0), stiffness=1e5)
    stepper = Stepper(arm, wall)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = PAPER_Q + rng.normal(scale=0.01, size=3)
        dq, tau = rng.normal(size=3), rng.normal(size=3)
        x = wall.penetration(arm.tip_position(q))
        force = wall.force(x) * np.asarray(wall.normal)
        expected = arm.forward_dynamics(q, dq, tau, force)
        np.testing.assert_allclose(stepper.acceleration(q, dq, tau), expected, rtol=1e-10)


def test_undamped_peak_matches_effective_mass(arm: ArmModel, wall: Wall) -> None:
    """x_max = v₀ √(m_eff / K_e), m_eff = 1/(uᵀ M⁻¹ u), within 0.5 %."""
    q, dq = validate_reset(arm, wall, PAPER_Q, None, 0.1)
    kin = arm.kinematics(q)
    m_eff = effective_mass_free(operational_inertia(kin.J, kin.H_inv).M_inv, np.array([1.0, 0]))
    predicted = 0.1 * math.sqrt(m_eff / wall.stiffness)
    sim = simulated_impact(arm, wall, q, dq, t_end=0.03)
    assert sim.peak_penetration == pytest.approx(predicted, rel=5e-3)
    # half a period of the 1-D oscillator √(K_e/m_eff)
    assert sim.duration == pytest.approx(math.pi * math.sqrt(m_eff / wall.stiffness), rel=5e-3)


@pytest.mark.parametrize(
    ("model", "extra"),
    [("ideal_spring", {}), ("kelvin_voigt", {"damping": 200.0}), ("hunt_crossley", {})],
)
def test_rk4_matches_dop853_reference(arm: ArmModel, model: str, extra: dict) -> None:
    """Peak within 0.1 %, times within 0.05 ms of an event-detecting DOP853 integration."""
    wall = Wall((2.02, 0.0), (-1.0, 0.0), model=model, hunt_crossley_damping=1.0, **extra)
    q, dq = validate_reset(arm, wall, PAPER_Q, None, 0.5)
    ref = reference_impact(arm, wall, q, dq, rtol=1e-10, atol=1e-12)
    sim = simulated_impact(arm, wall, q, dq)
    assert sim.peak_penetration == pytest.approx(ref.peak_penetration, rel=1e-3)
    for name in ("contact_start", "time_of_peak", "contact_end"):
        assert abs(getattr(sim, name) - getattr(ref, name)) < 5e-5, name


def test_free_flight_conserves_energy(arm: ArmModel) -> None:
    stepper = Stepper(arm, Wall((50.0, 0.0), (-1.0, 0.0)))
    stepper.set_state(PAPER_Q, np.array([0.5, -0.3, 0.8]))
    e0 = stepper.energy()
    zero = np.zeros(3)
    for _ in range(10_000):  # 10 s
        stepper.step(zero)
    assert stepper.time == pytest.approx(10.0)
    assert abs(stepper.energy() - e0) / e0 < 1e-6
    assert not np.allclose(stepper.q, PAPER_Q)  # it did move


def test_divergence_guard_keeps_last_valid_state(arm: ArmModel, wall: Wall) -> None:
    stepper = Stepper(arm, wall, max_penetration=2e-4)
    q, dq = validate_reset(arm, wall, PAPER_Q, None, 0.1)
    stepper.set_state(q, dq)
    zero = np.zeros(3)
    with pytest.raises(DivergenceError, match="max_penetration"):
        for _ in range(20):
            stepper.step(zero)
    assert stepper.diverged
    frozen = stepper.q.copy()
    assert 0 < wall.penetration(arm.tip_position(frozen)) <= 2e-4
    steps = stepper.steps
    stepper.step(zero)  # no second error, time runs, state frozen
    assert stepper.steps == steps + 1
    np.testing.assert_array_equal(stepper.q, frozen)


def test_reset_is_a_step_of_its_own_and_clears_the_divergence(arm: ArmModel, wall: Wall) -> None:
    stepper = Stepper(arm, wall, max_penetration=2e-4)
    q, dq = validate_reset(arm, wall, PAPER_Q, None, 0.1)
    stepper.set_state(q, dq)
    with pytest.raises(DivergenceError):
        for _ in range(20):
            stepper.step(np.zeros(3))
    steps, t = stepper.steps, stepper.time
    stepper.reset(q, dq)
    assert stepper.steps == steps + 1  # the reset state gets a stamp no other state has
    assert stepper.time == pytest.approx(t + stepper.period)
    assert not stepper.diverged
    np.testing.assert_array_equal(stepper.q, q)  # not integrated
    np.testing.assert_array_equal(stepper.dq, dq)


def test_divergence_guard_catches_non_finite(arm: ArmModel) -> None:
    stepper = Stepper(arm, Wall((50.0, 0.0), (-1.0, 0.0)))
    stepper.set_state(PAPER_Q, np.zeros(3))
    with pytest.raises(DivergenceError, match="non-finite"):
        stepper.step(np.full(3, 1e300))
    np.testing.assert_array_equal(stepper.q, PAPER_Q)
    assert np.all(np.isfinite(stepper.dq))


# --- reset ---------------------------------------------------------------------------------
def test_net_motion_velocity_moves_tip_along_minus_n(arm: ArmModel, wall: Wall) -> None:
    dq = net_motion_velocity(arm, PAPER_Q, 0.1, wall)
    np.testing.assert_allclose(arm.jacobian(PAPER_Q) @ dq, [0.1, 0.0], atol=1e-12)
    # net motion only: dq lies in the range of H⁻¹ Jᵀ (no null component in the H-metric)
    kin = arm.kinematics(PAPER_Q)
    lam, *_ = np.linalg.lstsq(kin.H_inv @ kin.J.T, dq, rcond=None)
    np.testing.assert_allclose(kin.H_inv @ kin.J.T @ lam, dq, atol=1e-12)


@pytest.mark.parametrize(
    ("q", "dq", "speed", "match"),
    [
        (PAPER_Q[:2], None, 0.1, "3 values"),
        ([math.nan, 0, 0], None, 0.1, "finite"),
        ([4.0, 0, 0], None, 0.1, "limits"),
        ([0.0, 0.0, 0.0], None, 0.1, "inside the wall"),  # stretched arm reaches x = 3 m
        (PAPER_Q, None, -0.1, "approach_speed"),
        (PAPER_Q, None, math.inf, "approach_speed"),
        (PAPER_Q, [1.0, math.nan, 0], 0.1, "finite"),
        (PAPER_Q, [1.0, 0.0], 0.1, "3 values"),
    ],
)
def test_validate_reset_rejects(arm: ArmModel, wall: Wall, q, dq, speed, match) -> None:
    with pytest.raises(ValueError, match=match):
        validate_reset(arm, wall, np.asarray(q, float), dq, speed)


def test_validate_reset_rejects_singular_approach(arm: ArmModel) -> None:
    wall = Wall((3.5, 0.0), (-1.0, 0.0))
    with pytest.raises(ValueError, match="singular"):
        validate_reset(arm, wall, np.zeros(3), None, 0.1)
    _q, dq = validate_reset(arm, wall, np.zeros(3), np.zeros(3), 0.0)  # at rest is fine
    np.testing.assert_array_equal(dq, np.zeros(3))


# --- the float version against the numpy version -------------------------------------------
@pytest.mark.parametrize(
    ("model", "extra"),
    [
        ("ideal_spring", {}),
        ("kelvin_voigt", {"damping": 200.0}),
        ("hunt_crossley", {"hunt_crossley_damping": 1.0}),
    ],
)
def test_float_version_matches_numpy_version(arm: ArmModel, model: str, extra: dict) -> None:
    """Same RK4 stages on floats + closed-form tip as on arrays + Pinocchio, through an impact."""
    wall = Wall((2.0048, 0.0014), (-0.96, -0.28), model=model, **extra)  # 5 mm away
    fast = Stepper(arm, wall, max_penetration=1.0)
    slow = Stepper(arm, wall, max_penetration=1.0, closed_form=False)
    assert fast.uses_closed_form and not slow.uses_closed_form
    q, dq = validate_reset(arm, wall, PAPER_Q, None, 0.5)
    fast.set_state(q, dq)
    slow.set_state(q, dq)
    rng = np.random.default_rng(11)
    contact_steps = 0
    for _ in range(60):
        tau = rng.normal(scale=20.0, size=3)
        fast.step(tau)
        slow.step(tau)
        np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.dq, slow.dq, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(fast.tau, tau)
        contact_steps += fast.reading().in_contact
    assert 5 < contact_steps < 60  # the run went into the wall and came out


def test_other_arms_use_the_numpy_version(arm: ArmModel) -> None:
    xz_arm = ArmModel(task_axes=(0, 2))
    stepper = Stepper(xz_arm, Wall((50.0, 0.0), (-1.0, 0.0)))
    assert not stepper.uses_closed_form
    stepper.set_state(PAPER_Q, np.array([0.5, -0.3, 0.8]))
    stepper.step(np.zeros(3))
    reference = Stepper(arm, Wall((50.0, 0.0), (-1.0, 0.0)))  # same joints, far wall
    reference.set_state(PAPER_Q, np.array([0.5, -0.3, 0.8]))
    reference.step(np.zeros(3))
    np.testing.assert_allclose(stepper.q, reference.q, rtol=0, atol=1e-12)


def test_step_keeps_its_own_copy_of_the_torque(arm: ArmModel, wall: Wall) -> None:
    stepper = Stepper(arm, wall)
    stepper.set_state(PAPER_Q, np.zeros(3))
    tau = np.array([1.0, 2.0, 3.0])
    stepper.step(tau)
    tau[:] = 0.0
    np.testing.assert_array_equal(stepper.tau, [1.0, 2.0, 3.0])


# --- the peak within a step ----------------------------------------------------------------
def _largest_step_peak(stepper: Stepper, steps: int) -> tuple[float, float, float]:
    best = (-math.inf, math.nan, math.nan)
    for _ in range(steps):
        stepper.step(np.zeros(3))
        peak = stepper.step_peak()
        if peak.penetration > best[0]:
            best = (peak.penetration, peak.time, peak.force)
    return best


@pytest.mark.parametrize("stiffness", [1e5, 1e7])
def test_step_peak_is_the_reference_peak(arm: ArmModel, stiffness: float) -> None:
    """A 1 ms step against DOP853 with a peak event: exact, where the 1 ms samples are not
    (K_e = 1e7: a 4 ms pulse; the substep is made fine enough for the stiffer wall)."""
    wall = Wall((2.0, 0.0), (-1.0, 0.0), stiffness=stiffness)
    q, dq = validate_reset(arm, wall, PAPER_Q, None, 0.1)
    ref = reference_impact(arm, wall, q, dq)
    stepper = Stepper(arm, wall, substep=1e-4 if stiffness < 1e6 else 2.5e-5)
    stepper.set_state(q, dq)
    peak, time, force = _largest_step_peak(stepper, 30)
    assert peak == pytest.approx(ref.peak_penetration, rel=1e-9 if stiffness < 1e6 else 1e-7)
    assert time == pytest.approx(ref.time_of_peak, abs=1e-8)
    assert force == pytest.approx(stiffness * peak, rel=1e-12)


def test_step_peak_numpy_version_matches_float_version(arm: ArmModel) -> None:
    wall = Wall((2.0, 0.0), (-1.0, 0.0), model="kelvin_voigt", damping=300.0)
    fast = Stepper(arm, wall)
    slow = Stepper(arm, wall, closed_form=False)
    q, dq = validate_reset(arm, wall, PAPER_Q, None, 0.1)
    fast.set_state(q, dq)
    slow.set_state(q, dq)
    for _ in range(25):
        fast.step(np.zeros(3))
        slow.step(np.zeros(3))
        np.testing.assert_allclose(fast.step_peak(), slow.step_peak(), rtol=1e-9, atol=1e-12)
    # a rate-dependent wall: the force peak comes before the penetration peak
    stepper = Stepper(arm, wall)
    stepper.set_state(q, dq)
    peaks = []
    for _ in range(25):
        stepper.step(np.zeros(3))
        peaks.append(stepper.step_peak())
    top_x = max(peaks, key=lambda p: p.penetration)
    top_f = max(peaks, key=lambda p: p.force)
    assert top_f.force_time < top_x.time
    assert top_f.force >= wall.force(top_x.penetration, 0.0)


def test_step_peak_after_reset_and_divergence_is_the_current_state(arm: ArmModel) -> None:
    wall = Wall((2.0, 0.0), (-1.0, 0.0))
    stepper = Stepper(arm, wall, max_penetration=2e-4)
    q, dq = validate_reset(arm, wall, PAPER_Q, None, 0.1)
    stepper.set_state(q, dq)
    peak = stepper.step_peak()
    assert peak.penetration == pytest.approx(stepper.reading().penetration, abs=1e-15)
    assert peak.time == stepper.time
    with pytest.raises(DivergenceError):
        for _ in range(20):
            stepper.step(np.zeros(3))
    stepper.step(np.zeros(3))
    after = stepper.step_peak()
    assert after.time == stepper.time
    assert after.penetration == pytest.approx(stepper.reading().penetration)
