"""The sampled linear impact model and the Hermite helpers, against independent computations.

- the matrix-exponential solution against DOP853 integrations of the same linear equations in
  the full joint coordinates δθ (held torque integrated period by period, wall switched at the
  events);
- with the continuous law and h2 = 0 against DOP853 of the 2-D task-space model
  ẍ = −A ẋ + M⁻¹ n K_e x (eqs. 33–34), to which it reduces;
- the batch peaks against the single exact ones; the spectral radius against a monodromy matrix
  integrated by DOP853.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from impact_dynamics import ArmModel, PlanarChain, operational_inertia
from impact_dynamics.linear.error_budget import error_budget
from impact_dynamics.linear.hermite import (
    hermite_peak,
    hermite_peak_batch,
    hermite_rate,
    hermite_root,
    hermite_value,
)
from impact_dynamics.linear.sampled_impact import SampledImpactModel, damping_gain
from impact_dynamics.linear.sampled_simulation import peak_penetration_sampled_batch
from impact_dynamics.linear.sampled_stability import stable_h1_limit

PAPER_Q = np.radians([60.0, -60.0, -60.0])
KD = (200.0, 150.0, 100.0)
U = np.array([1.0, 0.0])


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel()


def _model(arm: ArmModel, q=PAPER_Q, **kw) -> SampledImpactModel:
    args = {"h1": 1.0, "h2": 1.0, "wall_stiffness": 1e5, "period": 1e-3, **kw}
    return SampledImpactModel.from_arm(arm, q, U, KD, **args)


# --- Hermite -------------------------------------------------------------------------------
def test_hermite_reproduces_a_cubic_and_finds_its_peak_and_root() -> None:
    def p(t):
        return 1.0 + 2.0 * t - 3.0 * t**2 - 0.5 * t**3

    def dp(t):
        return 2.0 - 6.0 * t - 1.5 * t**2

    t0, h = 0.1, 0.8
    args = (p(t0), dp(t0), p(t0 + h), dp(t0 + h), h)
    for s in (0.0, 0.3, 0.77, 1.0):
        assert hermite_value(*args, s) == pytest.approx(p(t0 + s * h), abs=1e-13)
        assert hermite_rate(*args, s) == pytest.approx(dp(t0 + s * h), abs=1e-12)
    t_star = (-6.0 + math.sqrt(36.0 + 12.0)) / 3.0  # dp = 0
    s, peak = hermite_peak(*args)
    assert t0 + s * h == pytest.approx(t_star, abs=1e-12)
    assert peak == pytest.approx(p(t_star), abs=1e-13)
    batch_s, batch_peak = hermite_peak_batch(*(np.array([v]) for v in args[:4]), h)
    assert batch_s[0] == pytest.approx(s) and batch_peak[0] == pytest.approx(peak)
    # root of p between 0.5 and 1.0
    r0, r1 = 0.5, 1.0
    s = hermite_root(p(r0), dp(r0), p(r1), dp(r1), r1 - r0)
    assert p(r0 + s * (r1 - r0)) == pytest.approx(0.0, abs=1e-12)


def test_hermite_peak_of_a_sampled_sine_is_far_better_than_the_samples() -> None:
    omega, h = 150.0, 1e-4
    t0 = math.pi / (2 * omega) - 0.37 * h
    x = [math.sin(omega * t) for t in (t0, t0 + h)]
    v = [omega * math.cos(omega * t) for t in (t0, t0 + h)]
    _, peak = hermite_peak(x[0], v[0], x[1], v[1], h)
    assert abs(peak - 1.0) < 1e-7 < 1.0 - max(x)


def test_hermite_peak_without_a_bracket_returns_the_larger_end() -> None:
    assert hermite_peak(1.0, 1.0, 2.0, 1.0, 0.1) == (1.0, 2.0)
    assert hermite_peak(2.0, -1.0, 1.0, -1.0, 0.1) == (0.0, 2.0)


# --- the linear model against DOP853 of the same equations in δθ ---------------------------
def _dop853_linear(model: SampledImpactModel, dq0: np.ndarray, t_end: float) -> dict:
    """Integrate H δθ̈ = τ − s K_e Jᵀu uᵀJ δθ (s = [uᵀJ δθ > 0]), τ from the law: held over
    each period (−D θ̇ at its start) or continuous; events at contact changes and at ẋ = 0."""
    n = model.n
    H_inv = np.linalg.inv(model.H)
    c = model.u @ model.J
    K = model.wall_stiffness * np.outer(c, c)
    held = model.period > 0.0

    def rhs(contact, tau):
        def f(_t, y):
            d, v = y[:n], y[n:]
            force = -K @ d if contact else 0.0
            torque = tau if held else -model.D @ v
            return np.concatenate([v, H_inv @ (torque + force)])

        return f

    def x_of(_t, y):
        return c @ y[:n]

    x_of.terminal = True
    x_of.direction = -1.0

    def rate(_t, y):
        return c @ y[n:]

    rate.direction = -1.0
    y = np.concatenate([np.zeros(n), dq0])
    period = model.period if held else t_end
    peak, t_peak, t = -math.inf, math.nan, 0.0
    for k in range(math.ceil(t_end / period)):
        tau = -model.D @ y[n:]
        sol = solve_ivp(
            rhs(True, tau),
            (t, (k + 1) * period),
            y,
            method="DOP853",
            rtol=1e-12,
            atol=1e-16,
            events=(x_of, rate),
        )
        for tp, yp in zip(sol.t_events[1], sol.y_events[1], strict=True):
            if c @ yp[:n] > peak:
                peak, t_peak = float(c @ yp[:n]), float(tp)
        if sol.status == 1:
            y_end = sol.y_events[0][0]
            return {
                "peak": peak,
                "time": t_peak,
                "end": float(sol.t_events[0][0]),
                "speed_out": -float(c @ y_end[n:]),
            }
        t, y = (k + 1) * period, sol.y[:, -1]
    return {"peak": peak, "time": t_peak, "end": math.inf, "speed_out": 0.0}


@pytest.mark.parametrize(
    "gains",
    [
        {"h1": 0.0},
        {"h1": 1.0},
        {"h1": 5.0, "h2": 0.0},
        {"h1": 20.0},
        {"h1": 1.0, "period": 0.0},
        {"h1": 20.0, "h2": 3.0, "period": 0.0},
    ],
)
def test_matrix_exponential_solution_matches_dop853(arm: ArmModel, gains: dict) -> None:
    model = _model(arm, **gains)
    dq0 = model.net_approach(0.1)
    got = model.simulate(dq0)
    ref = _dop853_linear(model, dq0, 0.08)
    assert got.peak_penetration == pytest.approx(ref["peak"], rel=1e-8)
    assert got.time_of_peak == pytest.approx(ref["time"], abs=1e-9)
    assert got.peak_force == pytest.approx(1e5 * ref["peak"], rel=1e-8)
    if math.isfinite(ref["end"]):
        assert got.separated
        assert got.contact_duration == pytest.approx(ref["end"], abs=1e-9)
        assert got.separation_velocity == pytest.approx(ref["speed_out"], rel=1e-6, abs=1e-12)
        assert got.restitution == pytest.approx(ref["speed_out"] / 0.1, rel=1e-6, abs=1e-10)
    else:
        assert not got.separated and got.contact_duration == math.inf


def test_undamped_impact_is_the_frictionless_mass_spring(arm: ArmModel) -> None:
    """h1 = h2 = 0: x(t) = v₀/ω sin ωt with ω² = K_e uᵀ M⁻¹ u, restitution 1."""
    model = _model(arm, h1=0.0, h2=0.0)
    got = model.simulate(approach_speed=0.1)
    kin = arm.kinematics(PAPER_Q)
    omega = math.sqrt(1e5 * U @ operational_inertia(kin.J, kin.H_inv).M_inv @ U)
    assert got.peak_penetration == pytest.approx(0.1 / omega, rel=1e-10)
    assert got.time_of_peak == pytest.approx(math.pi / (2 * omega), rel=1e-9)
    assert got.contact_duration == pytest.approx(math.pi / omega, rel=1e-9)
    assert got.restitution == pytest.approx(1.0, rel=1e-9)


def test_contact_onset_from_a_distance(arm: ArmModel) -> None:
    """Starting 1 mm before the wall with no torque: the same impact, 10 ms later."""
    model = _model(arm, h1=0.0, h2=0.0)
    on_wall = model.simulate(approach_speed=0.1)
    before = model.simulate(approach_speed=0.1, initial_penetration=-1e-3)
    assert before.contact_start == pytest.approx(0.01, rel=1e-9)
    assert before.peak_penetration == pytest.approx(on_wall.peak_penetration, rel=1e-9)
    assert before.time_of_peak == pytest.approx(0.01 + on_wall.time_of_peak, rel=1e-9)
    assert before.contact_duration == pytest.approx(on_wall.contact_duration, rel=1e-8)


def test_continuous_net_only_model_is_the_task_space_model(arm: ArmModel) -> None:
    """Period 0, h2 = 0: θ̇ stays net (θ̇ = J_H⁺ ẋ) and the tip obeys ẍ = −A ẋ + M⁻¹ n K_e x."""
    q = PlanarChain.from_arm(arm).inverse(np.array([2.0, 0.0]), 0.6, 1)
    model = _model(arm, q, h1=2.0, h2=0.0, period=0.0)
    kin = arm.kinematics(q)
    op = operational_inertia(kin.J, kin.H_inv)
    A = 2.0 * kin.J @ kin.H_inv @ np.diag(KD) @ op.J_H_pinv

    def f(_t, y):  # y = (p − p₀, ṗ) of the tip; x = uᵀ(p − p₀)
        x = U @ y[:2]
        return np.concatenate([y[2:], -A @ y[2:] - op.M_inv @ U * 1e5 * max(x, 0.0)])

    def rate(_t, y):
        return U @ y[2:]

    rate.direction = -1.0
    ref = solve_ivp(f, (0, 0.05), [0, 0, 0.1, 0], "DOP853", rtol=1e-12, atol=1e-16, events=rate)
    peak = U @ ref.y_events[0][0][:2]
    assert model.simulate(approach_speed=0.1).peak_penetration == pytest.approx(peak, rel=1e-8)


# --- budget, batch, stability -----------------------------------------------------------------
def test_error_budget_telescopes(arm: ArmModel) -> None:
    model = _model(arm, h1=5.0)
    budget = error_budget(model, 0.1)
    simulated = 0.99 * budget.linear
    causes = budget.causes(simulated)
    assert sum(causes.values()) == pytest.approx(budget.one_d / simulated - 1.0, abs=1e-12)
    assert budget.linear == model.simulate(approach_speed=0.1).peak_penetration
    # with h2 = 0 there is no null motion to switch off
    no_null = error_budget(_model(arm, h1=5.0, h2=0.0), 0.1)
    assert no_null.no_null == pytest.approx(no_null.continuous, rel=1e-12)


def test_batch_peaks_match_the_exact_ones(arm: ArmModel) -> None:
    planar = PlanarChain.from_arm(arm)
    qs = [PAPER_Q] + [planar.inverse(np.array([2.0, 0.0]), phi, 1) for phi in (0.3, 0.6, -0.4)]
    H = np.array([arm.mass_matrix(q) for q in qs])
    J = np.array([arm.jacobian(q) for q in qs])
    for gains in ({"h1": 1.0, "h2": 1.0, "period": 1e-3}, {"h1": 20.0, "h2": 0.5, "period": 0.0}):
        batch = peak_penetration_sampled_batch(
            H, J, U, KD, wall_stiffness=1e5, approach_speed=0.1, **gains
        )
        exact = [_model(arm, q, **gains).simulate(approach_speed=0.1).peak_penetration for q in qs]
        np.testing.assert_allclose(batch, exact, rtol=1e-6)


def test_spectral_radius_matches_an_integrated_monodromy_matrix(arm: ArmModel) -> None:
    """One period of the held loop in contact integrated by DOP853 from each basis vector."""
    model = _model(arm, h1=25.0)
    n = model.n
    H_inv = np.linalg.inv(model.H)
    c = model.u @ model.J

    def f(_t, y):  # y = (x, θ̇, τ)
        return np.concatenate([[c @ y[1 : n + 1]], H_inv @ (y[n + 1 :] - 1e5 * c * y[0]), [0] * n])

    columns = []
    for i in range(n + 1):
        y0 = np.zeros(2 * n + 1)
        y0[i] = 1.0
        y0[n + 1 :] = -model.D @ y0[1 : n + 1]
        end = solve_ivp(f, (0, 1e-3), y0, "DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
        columns.append(end[: n + 1])
    radius = max(abs(np.linalg.eigvals(np.array(columns).T)))
    assert model.spectral_radius() == pytest.approx(radius, rel=1e-8)


def test_stability_limit_brackets_the_unit_radius(arm: ArmModel) -> None:
    limit = stable_h1_limit(_model(arm, h2=1.0))
    for h1, contact in ((limit.h1_limit, True), (limit.h1_limit_free, False)):
        assert _model(arm, h1=h1 * (1 - 1e-5)).spectral_radius(contact) < 1.0
        assert _model(arm, h1=h1 * (1 + 1e-5)).spectral_radius(contact) > 1.0
    assert limit.margin() == limit.margin(1.0) == pytest.approx(limit.h1_limit)
    assert stable_h1_limit(_model(arm, period=0.0)).h1_limit == math.inf
    # a slower controller tolerates less damping
    assert stable_h1_limit(_model(arm, period=2e-3)).h1_limit < limit.h1_limit


def test_damping_gain_is_the_controller_law(arm: ArmModel) -> None:
    from impact_dynamics.law.damping import scaled_damping_torque

    kin = arm.kinematics(PAPER_Q)
    op = operational_inertia(kin.J, kin.H_inv)
    dq = np.array([0.3, -0.2, 0.5])
    tau = scaled_damping_torque(np.asarray(KD), dq, kin.J, op.J_H_pinv, 2.0, 0.7).total
    np.testing.assert_allclose(-damping_gain(kin.J, kin.H_inv, KD, 2.0, 0.7) @ dq, tau)


@pytest.mark.parametrize(
    "kw",
    [
        {"h1": -1.0},
        {"h2": math.nan},
        {"period": -1e-3},
        {"wall_stiffness": 0.0},
    ],
)
def test_bad_values_are_refused(arm: ArmModel, kw: dict) -> None:
    with pytest.raises(ValueError):
        _model(arm, **kw)


def test_bad_simulation_arguments_are_refused(arm: ArmModel) -> None:
    model = _model(arm)
    with pytest.raises(ValueError, match="not moving into"):
        model.simulate(approach_speed=0.0)
    with pytest.raises(ValueError, match="initial_penetration"):
        model.simulate(initial_penetration=1e-3)
    with pytest.raises(ValueError, match="does not reach"):
        model.simulate(approach_speed=0.1, initial_penetration=-1.0, horizon=0.01)
    with pytest.raises(ValueError):
        SampledImpactModel.from_matrices(
            np.eye(3), np.zeros((2, 2)), U, KD, h1=1, h2=1, wall_stiffness=1e5, period=1e-3
        )
