"""The safe approach speed (issue 35): /plan_impact's ``max_approach_speed`` for a force limit,
checked against the lockstep simulator through the ROS graph (the controller's default gate;
the Panda under gravity, compensated): an impact at that speed peaks at the limit to 1 %, one
5 % faster exceeds it. The effective-mass baseline is checked against its own formula on
Pinocchio's inertia, independently of the planner's code."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from impact_bringup.testing import ImpactRig
from impact_dynamics.model.robots import ROBOTS, load_robot

#: ISO/TS 15066's example for the hand and fingers (Annex A, config/body_regions.yaml):
#: transient force 2 × 140 N, effective spring constant 75 N/mm.
HAND_FORCE, HAND_STIFFNESS = 280.0, 75000.0
GRAVITY = {"paper_3r": [0.0, 0.0, 0.0], "panda": [0.0, 0.0, -9.81]}
#: (contact point, wall normal) of each arm: its default wall first, then other points
POINTS = {
    "paper_3r": [((2.0, 0.0), (-1.0, 0.0)), ((1.6, 0.8), (-1.0, 0.0)), ((1.2, 1.4), (0.0, -1.0))],
    "panda": [((0.5, 0.0, 0.2), (0.0, 0.0, 1.0)), ((0.45, 0.15, 0.25), (0.0, 0.0, 1.0)),
              ((0.6, -0.1, 0.15), (0.0, 0.0, 1.0))],
}  # fmt: skip


def _rig(robot: str) -> ImpactRig:
    g = {"gravity": GRAVITY[robot]} if any(GRAVITY[robot]) else {}
    sim = {**g, "wall_stiffness": HAND_STIFFNESS}
    return ImpactRig("single_threaded", controller=dict(g), simulator=sim, planner=g, robot=robot)


#: The force limit of each arm's force-bound test [N]: the hand's for the paper arm; for the
#: Panda one that binds before its joint speed limits (2.2-2.6 rad/s, reached near 0.1-0.2 m/s
#: in the postures of its table, long before the hand's 280 N).
FORCE_LIMIT = {"paper_3r": HAND_FORCE, "panda": 20.0}


@pytest.mark.parametrize("robot", ["paper_3r", "panda"])
def test_max_approach_speed_keeps_the_force_at_the_limit(robot: str) -> None:
    limit = FORCE_LIMIT[robot]
    rig = _rig(robot)
    try:
        for point, normal in POINTS[robot]:
            plan = rig.plan(
                point,
                normal,
                criterion="max_approach_speed",
                force_limit=limit,
                wall_stiffness=HAND_STIFFNESS,
            )
            speed = plan.max_approach_speed
            assert math.isfinite(speed) and speed > 0.0, plan.message
            assert plan.max_approach_speed_limited_by == "force_limit", (point, plan)
            assert plan.criterion_value == speed
            forces = [
                rig.impact(plan.configuration.position, 0.1, speed * f, (point, normal)).peak_force
                for f in (1.0, 1.05)
            ]
            assert forces[0] == pytest.approx(limit, rel=1e-2), (point, speed, forces)
            assert forces[1] > limit, (point, speed, forces)
            # active damping and the posture allow more than the arm's effective mass alone
            assert speed > plan.max_approach_speed_effective_mass > 0.0
    finally:
        rig.close()


def test_the_fastest_posture_keeps_the_joints_within_their_limits() -> None:
    """At the hand's 280 N the Panda's a_x posture reaches a joint's speed limit long before
    the force limit; the max_approach_speed posture is planned for the joint limits too and
    allows several times the speed. At its v_max the simulated run keeps every joint within
    its limit through the approach and the impact (the controller would drop a state beyond
    them and the lockstep run would stall) and stays under the force limit."""
    desc = ROBOTS["panda"]
    rig = _rig("panda")
    try:
        limits = {"force_limit": HAND_FORCE, "wall_stiffness": HAND_STIFFNESS}
        a_x = rig.plan(desc.wall_point, desc.wall_normal, **limits)
        fastest = rig.plan(desc.wall_point, desc.wall_normal, "max_approach_speed", **limits)
        speed = fastest.max_approach_speed
        impact = rig.impact(fastest.configuration.position, 0.1, speed)
    finally:
        rig.close()
    assert a_x.max_approach_speed_limited_by == "joint_speed"
    assert a_x.max_approach_speed == a_x.max_approach_speed_joint_limit
    assert speed > 3 * a_x.max_approach_speed
    assert impact.stalls == 0 and impact.timeout_steps == 0
    assert impact.peak_force <= HAND_FORCE * 1.01
    assert fastest.max_approach_speed_peak_force == pytest.approx(impact.peak_force, rel=5e-3)


def test_the_answer_says_when_the_force_is_not_proportional_to_the_speed() -> None:
    """The paper arm's 1000 N m limits never bind: one prediction suffices. With 40 N m limits
    (the controller's and the planner's) its held damping saturates on the way to the limit:
    the speed is searched, and the saturated impact at it still peaks at F_max."""
    desc = ROBOTS["paper_3r"]
    limits = {"force_limit": HAND_FORCE, "wall_stiffness": HAND_STIFFNESS}
    rig = _rig("paper_3r")
    try:
        free = rig.plan(desc.wall_point, desc.wall_normal, **limits)
    finally:
        rig.close()
    assert not free.max_approach_speed_searched
    assert free.max_approach_speed_peak_force == pytest.approx(HAND_FORCE, rel=1e-3)
    low = {"torque_limit": [40.0, 40.0, 40.0]}
    rig = ImpactRig(
        "single_threaded",
        controller=low,
        simulator={"wall_stiffness": HAND_STIFFNESS},
        planner=low,
        robot="paper_3r",
    )
    try:
        cut = rig.plan(desc.wall_point, desc.wall_normal, **limits)
        impact = rig.impact(cut.configuration.position, 0.1, cut.max_approach_speed)
    finally:
        rig.close()
    assert cut.max_approach_speed_searched
    assert cut.max_approach_speed < 0.95 * free.max_approach_speed  # the limits cost speed
    assert impact.peak_force == pytest.approx(HAND_FORCE, rel=1e-2)


def test_effective_mass_baseline_from_pinocchios_inertia() -> None:
    """v = F / sqrt(μ k) with μ = 1/(uᵀ (J H⁻¹ Jᵀ) u) from Pinocchio's crba and frame Jacobian
    (this test's own arithmetic), at the plan's configuration."""
    desc = ROBOTS["panda"]
    arm = load_robot("panda").arm
    rig = _rig("panda")
    try:
        plan = rig.plan(
            desc.wall_point, desc.wall_normal, force_limit=HAND_FORCE,
            wall_stiffness=HAND_STIFFNESS, body_mass=0.6,
        )  # fmt: skip
        no_limit = rig.plan(desc.wall_point, desc.wall_normal)
    finally:
        rig.close()
    q = np.asarray(plan.configuration.position)
    data = arm.model.createData()
    H = pin.crba(arm.model, data, q)
    H = np.triu(H) + np.triu(H, 1).T
    J = pin.computeFrameJacobian(arm.model, data, q, arm.tip_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    u = -np.asarray(desc.wall_normal)
    m_u = 1.0 / float(u @ J @ np.linalg.solve(H, J.T) @ u)
    mu = m_u * 0.6 / (m_u + 0.6)  # the hand's 0.6 kg (ISO/TS 15066 Table A.3)
    expected = HAND_FORCE / math.sqrt(mu * HAND_STIFFNESS)
    assert plan.max_approach_speed_effective_mass == pytest.approx(expected, rel=1e-9)
    assert math.isnan(no_limit.max_approach_speed)  # not asked: NaN (REP 117)


def test_a_bad_force_limit_is_refused_by_name() -> None:
    rig = _rig("paper_3r")
    try:
        for fields, words in (
            ({"force_limit": -1.0}, "force_limit"),
            ({"force_limit": math.inf}, "force_limit"),
            ({"force_limit": 280.0, "body_mass": -1.0}, "body_mass"),
            ({"criterion": "max_approach_speed"}, "needs force_limit"),
        ):
            with pytest.raises(AssertionError, match=words):
                rig.plan((2.0, 0.0), (-1.0, 0.0), **fields)
        assert rig.plan((2.0, 0.0), (-1.0, 0.0)).success
    finally:
        rig.close()


def test_body_regions_are_data_with_their_source(tmp_path) -> None:
    from impact_dynamics.model.body_regions import body_region, load_body_regions

    regions = load_body_regions()
    hand = body_region("hand")
    # the issue's (and ISO/TS 15066's) example: 140 N quasi-static, twice transient, 75 N/mm
    assert (hand.force_quasi_static, hand.force_transient) == (140.0, 280.0)
    assert hand.stiffness == 75000.0 and hand.mass == 0.6
    assert len(regions) >= 10
    assert all(r.force_transient >= r.force_quasi_static for r in regions.values())
    bad = tmp_path / "regions.yaml"
    bad.write_text(
        "regions:\n  knee: {force_quasi_static: 1, force_transient: 2, stiffness: 0, mass: 1}\n"
    )
    with pytest.raises(ValueError, match="stiffness must be > 0"):
        load_body_regions(bad)
    with pytest.raises(ValueError, match="known: skull"):
        body_region("tail")


def test_a_study_maps_the_safe_speed() -> None:
    """One point of the Panda's table study with the hand's limits: each plan's and the nominal
    posture's v_max in the row, the speed gain over the nominal one, and the nominal posture's
    v_max checked by the study's own lockstep loop (the simulator's stepper and the law)."""
    from impact_bringup.study.case import CaseRunner, StudySpec
    from impact_bringup.study.lockstep_impact import lockstep_impact
    from impact_bringup.study.surface import plane_grid
    from impact_sim.contact import Wall
    from impact_sim.stepper import Stepper

    spec = StudySpec(
        robot="panda",
        criteria=("a_x", "max_approach_speed"),
        force_limit=20.0,
        wall_stiffness=HAND_STIFFNESS,
        body_mass=0.6,
        starts=128,
    )
    runner = CaseRunner(spec)
    (point,) = plane_grid((0.5, 0.0, 0.2), (0.0, 0.0, 1.0), (0.0, 0.0), (1, 1))
    row = runner.run(point)
    assert row["status"] == "ok", row["reason"]
    assert set(spec.columns()) >= {"nominal_max_speed", "speed_gain_max_approach_speed"}
    for label in ("plan_a_x", "plan_max_approach_speed", "nominal"):
        assert row[f"{label}_max_speed"] > 0.0 and row[f"{label}_max_speed_limited_by"]
    nominal = row["nominal_max_speed"]
    gain = row["plan_max_approach_speed_max_speed"] / nominal - 1.0
    assert row["speed_gain_max_approach_speed"] == pytest.approx(gain)
    q = np.array([float(v) for v in row["nominal_q"].split()])
    wall = Wall((0.5, 0.0, 0.2), (0.0, 0.0, 1.0), HAND_STIFFNESS)
    stepper = Stepper(runner.arm, wall, period=spec.control_period, substep=spec.substep)
    impact = lockstep_impact(
        stepper, runner.law, runner.gate, q, approach_speed=nominal, duration=spec.duration
    )
    if row["nominal_max_speed_limited_by"] == "force_limit":
        assert impact.metrics.peak_force == pytest.approx(20.0, rel=1e-2)
    else:
        assert impact.metrics.peak_force < 20.0
