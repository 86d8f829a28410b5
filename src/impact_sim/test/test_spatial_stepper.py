"""The simulator's integration for a spatial arm (issue 16): the Panda against a plane in 3-D,
checked against an independent DOP853 integration (impact_sim.accuracy), energy and gravity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impact_dynamics.model.robots import ROBOTS, load_robot
from impact_dynamics.planning.planner_choice import impact_planner
from impact_sim.accuracy import reference_impact, simulated_impact
from impact_sim.contact import Wall
from impact_sim.reset import net_motion_velocity, validate_reset
from impact_sim.stepper import Stepper

PANDA = ROBOTS["panda"]


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda").arm


@pytest.mark.parametrize(
    ("point", "normal"),
    [((0.5, 0.0, 0.2), (0.0, 0.0, 1.0)), ((0.45, 0.1, 0.3), (-0.3, 0.2, 0.9))],
)
def test_panda_impact_matches_dop853(panda, point, normal) -> None:
    wall = Wall(point, normal)
    plan = impact_planner(panda, np.asarray(PANDA.kd), starts=128).plan(point, normal)
    dq = net_motion_velocity(panda, plan.q, 0.1, wall)
    reference = reference_impact(panda, wall, plan.q, dq, t_end=0.05)
    simulated = simulated_impact(panda, wall, plan.q, dq, t_end=0.05)
    assert simulated.peak_penetration == pytest.approx(reference.peak_penetration, rel=1e-7)
    assert simulated.time_of_peak == pytest.approx(reference.time_of_peak, abs=1e-7)
    assert simulated.contact_end == pytest.approx(reference.contact_end, abs=1e-7)
    # the undamped peak is v0 sqrt(m/K_e) with the frictionless-wall mass, to a few per cent
    assert reference.peak_penetration == pytest.approx(
        0.1 * math.sqrt(plan.effective_mass / wall.stiffness), rel=0.05
    )


def test_energy_is_conserved_with_gravity(panda) -> None:
    arm = load_robot("panda", gravity=(0.0, 0.0, -9.81)).arm
    stepper = Stepper(arm, Wall((0.5, 0.0, 0.2), (0.0, 0.0, 1.0)))
    q = np.asarray(PANDA.nominal_q)
    stepper.set_state(q, np.zeros(7))
    e0 = stepper.energy()
    for _ in range(200):
        stepper.step(np.zeros(7))
    assert float(np.max(np.abs(stepper.q - q))) > 0.01  # it falls
    assert stepper.energy() == pytest.approx(e0, abs=1e-6)


def test_spatial_walls_are_checked(panda) -> None:
    with pytest.raises(ValueError, match="same number of components"):
        Wall((0.5, 0.0, 0.2), (0.0, 1.0))
    with pytest.raises(ValueError, match="2 or 3"):
        Wall((0.5, 0.0, 0.2, 1.0), (0.0, 0.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="2-D wall"):
        Stepper(panda, Wall((2.0, 0.0), (-1.0, 0.0)))
    wall = Wall((0.5, 0.0, 0.2), (0.0, 0.0, 3.0))
    assert wall.normal == (0.0, 0.0, 1.0)
    assert wall.penetration((0.5, 0.1, 0.19)) == pytest.approx(0.01)
    # a configuration below the table is refused by the reset
    below = np.asarray(PANDA.nominal_q)
    with pytest.raises(ValueError, match="inside the wall"):
        validate_reset(panda, Wall((0.0, 0.0, 0.6), (0.0, 0.0, 1.0)), below, None, 0.1)


def test_panda_within_step_peak_is_the_reference_peak(panda) -> None:
    """The exact peak the simulator publishes (ContactState.peak_penetration) for a spatial
    arm: the largest within-step peak over the impact equals DOP853's peak."""
    point, normal = (0.5, 0.0, 0.2), (0.0, 0.0, 1.0)
    wall = Wall(point, normal)
    plan = impact_planner(panda, np.asarray(PANDA.kd), starts=128).plan(point, normal)
    dq = net_motion_velocity(panda, plan.q, 0.1, wall)
    reference = reference_impact(panda, wall, plan.q, dq, t_end=0.05)
    stepper = Stepper(panda, wall)
    stepper.set_state(plan.q, dq)
    peaks = []
    for _ in range(50):
        stepper.step(np.zeros(panda.n))
        peaks.append(stepper.step_peak().penetration)
    assert max(peaks) == pytest.approx(reference.peak_penetration, rel=1e-6)
    assert max(peaks) > 1e-5
