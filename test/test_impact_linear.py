"""The sampled linear impact model against the simulator's stepper and an independent DOP853
integration of the full nonlinear dynamics, both under the real 1 kHz control law (no ROS).

Also: the simulator's within-step peak against the same reference, and the stability limit of
the sampled loop confirmed by simulating just below and just above it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from impact_control.law import ImpactControlLaw
from impact_dynamics import ArmModel, PlanarChain, operational_inertia
from impact_dynamics.law.damping import scaled_damping_torque
from impact_dynamics.law.saturation import saturate_net_first
from impact_dynamics.linear.path_impact import PathImpactModel
from impact_dynamics.linear.sampled_impact import SampledImpactModel
from impact_dynamics.linear.sampled_stability import stable_h1_limit
from impact_sim.accuracy import reference_controlled_impact
from impact_sim.contact import Wall
from impact_sim.reset import net_motion_velocity
from impact_sim.stepper import Stepper

PAPER_Q = np.radians([60.0, -60.0, -60.0])
KD = (200.0, 150.0, 100.0)
WALL = Wall((2.0, 0.0), (-1.0, 0.0))
U = np.array([1.0, 0.0])
PERIOD = 1e-3


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel()


def _model(arm: ArmModel, q: np.ndarray, h1: float, h2: float = 1.0) -> SampledImpactModel:
    return SampledImpactModel.from_arm(
        arm, q, U, KD, h1=h1, h2=h2, wall_stiffness=WALL.stiffness, period=PERIOD
    )


def _stepper_impact(q: np.ndarray, h1: float, h2: float, t_end: float = 0.06) -> dict:
    """The simulator's stepper closed with the controller's law, 1 ms lockstep: the peak from
    the within-step peaks, separation from the substep crossing of the 1 ms samples."""
    stepper = Stepper(ArmModel(), WALL)
    law = ImpactControlLaw(ArmModel(), kd=KD, h1=h1, h2=h2, torque_limit=(1e6,) * 3)
    arm = ArmModel()
    stepper.set_state(q, net_motion_velocity(arm, q, 0.1, WALL))
    best = (-math.inf, math.nan)
    separation = math.nan
    x_prev = 0.0
    for _ in range(round(t_end / PERIOD)):
        out = law.compute(stepper.q, stepper.dq.tolist(), WALL.normal)
        stepper.step(np.array(out.tau_command))
        peak = stepper.step_peak()
        if peak.penetration > best[0]:
            best = (peak.penetration, peak.time)
        x = stepper.reading().penetration
        if math.isnan(separation) and x_prev > 0.0 >= x:
            separation = stepper.time
        x_prev = x
    return {"peak": best[0], "time": best[1], "separation_step_end": separation}


def _numpy_torque(arm: ArmModel, h1: float, h2: float):
    """The law of eqs. 16–20 from the numpy reference functions (not the controller's code)."""

    def torque(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        kin = arm.kinematics(q)
        op = operational_inertia(kin.J, kin.H_inv)
        return scaled_damping_torque(np.asarray(KD), dq, kin.J, op.J_H_pinv, h1, h2).total

    return torque


def _sweep_configuration(arm: ArmModel) -> np.ndarray:
    """A configuration off the paper's, on the self-motion of the same contact point."""
    return PlanarChain.from_arm(arm).inverse(np.array([2.0, 0.0]), 0.6, 1)


# --- against the simulator's stepper -------------------------------------------------------
@pytest.mark.parametrize("h1", [0.0, 1.0, 5.0, 20.0])
def test_linear_model_matches_the_stepper_at_every_h1(arm: ArmModel, h1: float) -> None:
    predicted = _model(arm, PAPER_Q, h1).simulate(approach_speed=0.1)
    simulated = _stepper_impact(PAPER_Q, h1, 1.0)
    assert predicted.peak_penetration == pytest.approx(simulated["peak"], rel=5e-4)
    assert predicted.time_of_peak == pytest.approx(simulated["time"], abs=5e-6)
    assert predicted.peak_force == pytest.approx(WALL.stiffness * simulated["peak"], rel=5e-4)
    # separation happens inside the step that ends at the first sample outside
    end = predicted.contact_start + predicted.contact_duration
    assert simulated["separation_step_end"] - PERIOD <= end <= simulated["separation_step_end"]


def test_linear_model_matches_the_stepper_off_the_paper_configuration(arm: ArmModel) -> None:
    q = _sweep_configuration(arm)
    for h1, h2 in ((1.0, 1.0), (1.0, 10.0), (10.0, 0.0)):
        predicted = _model(arm, q, h1, h2).simulate(approach_speed=0.1)
        simulated = _stepper_impact(q, h1, h2)
        assert predicted.peak_penetration == pytest.approx(simulated["peak"], rel=5e-4), (h1, h2)


# --- against the high-accuracy reference --------------------------------------------------
@pytest.mark.parametrize("h1", [1.0, 20.0])
def test_linear_model_and_stepper_match_dop853_with_held_torque(arm: ArmModel, h1: float) -> None:
    reference = reference_controlled_impact(
        arm,
        WALL,
        PAPER_Q,
        net_motion_velocity(arm, PAPER_Q, 0.1, WALL),
        _numpy_torque(arm, h1, 1.0),
        period=PERIOD,
        t_end=0.04,
        rtol=1e-10,
        atol=1e-13,
    )
    predicted = _model(arm, PAPER_Q, h1).simulate(approach_speed=0.1)
    simulated = _stepper_impact(PAPER_Q, h1, 1.0, t_end=0.04)
    # the simulator integrates the full equations: its peak is the reference's to RK4 accuracy
    assert simulated["peak"] == pytest.approx(reference.peak_penetration, rel=1e-7)
    assert simulated["time"] == pytest.approx(reference.time_of_peak, abs=1e-7)
    # the linear model drops only the configuration change and Coriolis terms
    assert predicted.peak_penetration == pytest.approx(reference.peak_penetration, rel=2e-4)
    assert predicted.time_of_peak == pytest.approx(reference.time_of_peak, abs=5e-6)
    if math.isfinite(reference.contact_end):
        assert predicted.contact_start + predicted.contact_duration == pytest.approx(
            reference.contact_end, abs=2e-5
        )


def test_sampled_peak_misses_a_short_pulse_that_the_within_step_peak_finds(
    arm: ArmModel,
) -> None:
    """At h1 = 20 the pulse lasts ~1.5 ms: the largest 1 ms sample is far below the peak."""
    stepper = Stepper(ArmModel(), WALL)
    law = ImpactControlLaw(ArmModel(), kd=KD, h1=20.0, h2=1.0, torque_limit=(1e6,) * 3)
    stepper.set_state(PAPER_Q, net_motion_velocity(arm, PAPER_Q, 0.1, WALL))
    samples, peaks = [], []
    for _ in range(10):
        out = law.compute(stepper.q, stepper.dq.tolist(), WALL.normal)
        stepper.step(np.array(out.tau_command))
        samples.append(stepper.reading().penetration)
        peaks.append(stepper.step_peak().penetration)
    assert max(peaks) > 1.05 * max(samples)
    assert all(p >= s for p, s in zip(peaks, samples, strict=True))


# --- stability of the sampled loop ----------------------------------------------------------
def _speed_growth(arm: ArmModel, h1: float) -> float:
    """max |θ̇| over the last 10 ms / over the first 10 ms of a 60 ms controlled impact."""
    stepper = Stepper(ArmModel(), WALL, max_penetration=1.0)
    law = ImpactControlLaw(ArmModel(), kd=KD, h1=h1, h2=1.0, torque_limit=(1e9,) * 3)
    stepper.set_state(PAPER_Q, net_motion_velocity(arm, PAPER_Q, 0.1, WALL))
    speeds = []
    for _ in range(60):
        out = law.compute(stepper.q, stepper.dq.tolist(), WALL.normal)
        stepper.step(np.array(out.tau_command))
        speeds.append(float(np.abs(stepper.dq).max()))
    return max(speeds[-10:]) / max(speeds[:10])


def test_stability_limit_is_where_the_simulated_loop_turns_unstable(arm: ArmModel) -> None:
    limit = stable_h1_limit(_model(arm, PAPER_Q, 1.0))
    assert 20.0 < limit.h1_limit < 100.0
    below = _model(arm, PAPER_Q, limit.h1_limit * (1 - 1e-4))
    above = _model(arm, PAPER_Q, limit.h1_limit * (1 + 1e-4))
    assert below.spectral_radius() < 1.0 < above.spectral_radius()
    # the full nonlinear simulation with the real law agrees on both sides of the limit
    assert _speed_growth(arm, 0.95 * min(limit.h1_limit, limit.h1_limit_free)) < 0.5
    assert _speed_growth(arm, 1.05 * max(limit.h1_limit, limit.h1_limit_free)) > 10.0


# --- the Panda: the model linearised at every period, with the controller's saturation ------
#: A configuration of the Panda's self-motion sweep on the table (the job's fig78_s04), where
#: the model linearised once at the contact configuration misses by 0.66 %: the curvature of
#: x(θ), the Coriolis torque and the change of H and J during contact, of one order and
#: partly cancelling.
PANDA_SWEEP_Q = np.array(
    [1.4547057668046457, 0.031244554483667284, -1.4194522713665247, -2.4761503865796572,
     -0.42544518135123643, 2.601063984258113, 1.846168600829877]
)  # fmt: skip
PANDA_U = np.array([0.0, 0.0, -1.0])  # down into the table (wall normal +z)


@pytest.fixture(scope="module")
def panda():
    from impact_dynamics.model.robots import ROBOTS, load_robot

    return load_robot("panda").arm, tuple(ROBOTS["panda"].kd)


def _panda_reference(arm: ArmModel, kd: tuple, q: np.ndarray, h1: float, limits) -> tuple:
    """The wall through the tip at q, and the DOP853 reference impact under the law of the
    numpy reference functions, saturated net-first to ``limits``."""
    wall = Wall(tuple(arm.tip_position(q)), (0.0, 0.0, 1.0))

    def torque(qk: np.ndarray, dqk: np.ndarray) -> np.ndarray:
        kin = arm.kinematics(qk)
        op = operational_inertia(kin.J, kin.H_inv)
        split = scaled_damping_torque(np.asarray(kd), dqk, kin.J, op.J_H_pinv, h1, 1.0)
        return np.array(saturate_net_first(split.net, split.null, limits).command)

    dq0 = net_motion_velocity(arm, q, 0.1, wall)
    reference = reference_controlled_impact(
        arm, wall, q, dq0, torque, period=PERIOD, t_end=0.03, rtol=1e-10, atol=1e-13
    )
    return wall, reference


def _panda_models(arm: ArmModel, kd: tuple, q: np.ndarray, h1: float, limits) -> tuple:
    gains = {"h1": h1, "h2": 1.0, "wall_stiffness": 1e5, "period": PERIOD}
    path = PathImpactModel.create(
        arm, q, PANDA_U, kd, torque_limit=limits, activation="always", **gains
    )
    frozen = SampledImpactModel.from_arm(arm, q, PANDA_U, kd, **gains)
    return path.simulate(approach_speed=0.1), frozen.simulate(approach_speed=0.1)


def test_path_model_matches_dop853_at_a_panda_sweep_configuration(panda) -> None:
    arm, kd = panda
    limits = tuple(arm.effort_limits)
    _, reference = _panda_reference(arm, kd, PANDA_SWEEP_Q, 1.0, limits)
    path, frozen = _panda_models(arm, kd, PANDA_SWEEP_Q, 1.0, limits)
    assert path.saturated_periods == 0
    # linearised once the model misses by more than the claimed 0.5 % here ...
    assert abs(frozen.peak_penetration / reference.peak_penetration - 1.0) > 5e-3
    # ... linearised again at every period it is a hundred times closer
    assert path.impact.peak_penetration == pytest.approx(reference.peak_penetration, rel=5e-4)
    assert path.impact.time_of_peak == pytest.approx(reference.time_of_peak, abs=2e-5)


def test_path_model_carries_the_controllers_saturation(panda) -> None:
    """At h1 = 20 the Panda's 12 N m wrist limits cut the held torque at the first sample
    (the job's baseline: the ready pose brought onto the table's contact point)."""
    from impact_dynamics.model.robots import ROBOTS
    from impact_dynamics.planning.contact_configuration import onto_contact_point

    arm, kd = panda
    desc = ROBOTS["panda"]
    q = onto_contact_point(arm, np.asarray(desc.nominal_q), np.asarray(desc.wall_point))
    limits = tuple(arm.effort_limits)
    _, reference = _panda_reference(arm, kd, q, 20.0, limits)
    path, frozen = _panda_models(arm, kd, q, 20.0, limits)
    assert path.saturated_periods >= 1
    # without the limits the model would damp harder than the arm can: too little penetration
    assert frozen.peak_penetration / reference.peak_penetration - 1.0 < -5e-3
    assert path.impact.peak_penetration == pytest.approx(reference.peak_penetration, rel=5e-4)
    unlimited = PathImpactModel.create(
        arm, q, PANDA_U, kd, h1=20.0, h2=1.0, wall_stiffness=1e5, period=PERIOD, activation="always"
    ).simulate(approach_speed=0.1)
    assert unlimited.saturated_periods == 0
    assert unlimited.impact.peak_penetration == pytest.approx(frozen.peak_penetration, rel=2e-3)


@pytest.mark.parametrize("h1", [1.0, 20.0])
def test_path_model_matches_the_stepper_on_the_paper_arm(arm: ArmModel, h1: float) -> None:
    q = _sweep_configuration(arm)
    path = PathImpactModel.create(
        arm,
        q,
        U,
        KD,
        h1=h1,
        h2=1.0,
        wall_stiffness=WALL.stiffness,
        period=PERIOD,
        activation="always",
    ).simulate(approach_speed=0.1)
    simulated = _stepper_impact(q, h1, 1.0)
    assert path.impact.peak_penetration == pytest.approx(simulated["peak"], rel=1e-4)
    assert path.impact.time_of_peak == pytest.approx(simulated["time"], abs=5e-6)


# --- beyond the stability limit: the model over the whole window ---------------------------
def test_path_model_follows_an_unstable_loop_over_the_window() -> None:
    """The planar 4R at 1.03 × its stability limit (the job's stability run): the loop grows
    after the first contact and the tip hits again, harder. Over the job's 0.1 s window the
    path model's largest penetration is the stepper's (the simulator and the controller's law
    in lockstep, every contact of the window) within 0.5 %; its first contact alone is not."""
    from impact_bringup.job.config import JobConfig
    from impact_bringup.study.lockstep_impact import lockstep_impact
    from impact_control.law import ContactGate
    from impact_dynamics.model.robots import load_robot
    from impact_dynamics.planning.contact_configuration import onto_contact_point

    config = JobConfig.for_robot("planar_4r")
    arm = load_robot("planar_4r").arm
    normal = np.asarray(config.wall_normal, dtype=float)
    q = onto_contact_point(arm, np.asarray(config.test_q), np.asarray(config.wall_point))
    predictor = config.predictor(arm, normal)
    h1 = 1.03 * predictor.stability_limit(q).h1_limit
    model = predictor.path_model(q, h1, 1.0)
    window = model.simulate(approach_speed=config.approach_speed, window=config.duration)
    first = model.simulate(approach_speed=config.approach_speed)
    law = ImpactControlLaw(
        arm, kd=config.kd, h1=h1, h2=1.0, torque_limit=arm.effort_limits.tolist()
    )
    simulated = lockstep_impact(
        Stepper(arm, Wall(config.wall_point, config.wall_normal)),
        law,
        ContactGate("always", 1.0, 0.05),
        q,
        approach_speed=config.approach_speed,
        duration=config.duration,
        stop_after_separation=False,
    ).metrics.peak_penetration
    assert window.impact.peak_penetration == pytest.approx(simulated, rel=5e-3)
    assert first.impact.peak_penetration < 0.5 * simulated  # the later contacts are larger
    assert window.impact.contact_start == first.impact.contact_start
