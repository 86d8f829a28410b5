"""The impact a real arm sees (issue 33): every prediction of /plan_impact is for the controller
as the user runs it — its default gate (``on_contact``: the first period in the wall undamped),
its gravity compensation (sent whether the gate is open or not) and its torque limits — checked
against the simulator in lockstep through the ROS graph, the three nodes in one process.

The oracles are the simulator's stepper (RK4 of the full nonlinear dynamics, its own contact
search) driven by the real controller node, and an independent DOP853 integration of the gated,
saturated, gravity-compensated loop (``test_path_model_matches_an_independent_gated_loop``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from impact_bringup.testing import ImpactRig
from impact_dynamics.conditions import ImpactConditions
from impact_dynamics.law.damping import scaled_damping_torque
from impact_dynamics.law.operational import operational_inertia
from impact_dynamics.law.saturation import saturate_net_first
from impact_dynamics.linear.path_impact import PathImpactModel
from impact_dynamics.model.robots import ROBOTS, load_robot
from impact_dynamics.planning.contact_configuration import onto_contact_point
from impact_sim.accuracy import reference_controlled_impact
from impact_sim.contact import Wall
from impact_sim.reset import net_motion_velocity

#: The prediction's claimed accuracy on the simulated peak (the issue's 0.5 %).
TOLERANCE = 5e-3
GRAVITY = {
    "paper_3r": [0.0, -9.81, 0.0],
    "planar_4r": [0.0, -9.81, 0.0],
    "panda": [0.0, 0.0, -9.81],
}
#: (controller parameters, gravity on) of each condition; the controller's default gate first
CONDITIONS = {
    "on_contact": ({}, False),
    "on_contact_gravity": ({}, True),
    "always": ({"activation": "always"}, False),
    "always_gravity": ({"activation": "always"}, True),
}


def _rig(robot: str, controller: dict, gravity: bool, **extra: object) -> ImpactRig:
    g = {"gravity": GRAVITY[robot]} if gravity else {}
    return ImpactRig(
        "single_threaded",
        controller={**controller, **g, **extra},
        simulator=g,
        planner={**g, **extra},
        robot=robot,
    )


@pytest.mark.parametrize("condition", list(CONDITIONS))
@pytest.mark.parametrize("robot", ["paper_3r", "planar_4r", "panda"])
def test_plan_predicts_the_lockstep_impact(robot: str, condition: str) -> None:
    """The default wall of each arm, the robot's defaults (its K_D, h1 = h2 = 1): the plan's
    linear prediction within 0.5 % of the simulated peak (before this issue the default
    controller penetrated 6 % to 155 % more than predicted, and with gravity up to 926 %)."""
    controller, gravity = CONDITIONS[condition]
    desc = ROBOTS[robot]
    rig = _rig(robot, controller, gravity)
    try:
        plan = rig.plan(
            desc.wall_point, desc.wall_normal, activation=controller.get("activation", "")
        )
        impact = rig.impact(plan.configuration.position, duration=0.2)
    finally:
        rig.close()
    assert impact.timeout_steps == 0
    predicted = plan.predicted_linear_peak_penetration
    assert predicted == pytest.approx(impact.peak_penetration, rel=TOLERANCE)


def test_plan_predicts_a_saturated_gated_impact_under_gravity() -> None:
    """The Panda at h1 = 20 with gravity and the default gate: the 12 N m wrist limits, of
    which the gravity compensation takes its share, cut the held torque; the plan's prediction
    (saturated as the controller saturates) still holds."""
    desc = ROBOTS["panda"]
    rig = _rig("panda", {"h1": 20.0}, True, kd=list(desc.kd))
    try:
        plan = rig.plan(desc.wall_point, desc.wall_normal, h1=20.0)
        q = np.asarray(plan.configuration.position)
        impact = rig.impact(q, duration=0.2)
    finally:
        rig.close()
    arm = load_robot("panda", gravity=GRAVITY["panda"]).arm
    conditions = ImpactConditions(
        h1=20.0, kd=desc.kd, torque_limit=tuple(arm.effort_limits), gravity=tuple(GRAVITY["panda"])
    )
    model = PathImpactModel.for_conditions(arm, q, -np.asarray(desc.wall_normal), conditions)
    assert model.simulate(approach_speed=0.1).saturated_periods >= 1  # the case is saturated
    predicted = plan.predicted_linear_peak_penetration
    assert predicted == pytest.approx(impact.peak_penetration, rel=TOLERANCE)


def test_planner_refuses_an_unknown_activation() -> None:
    rig = _rig("paper_3r", {}, False)
    try:
        with pytest.raises(AssertionError, match="activation"):
            rig.plan((2.0, 0.0), (-1.0, 0.0), activation="sometimes")
        with pytest.raises(AssertionError, match="contact_phase"):
            rig.plan((2.0, 0.0), (-1.0, 0.0), contact_phase=1.0)
        assert rig.plan((2.0, 0.0), (-1.0, 0.0)).success  # and it still answers
    finally:
        rig.close()


# --- the model against an independent integration of the gated loop -------------------------
def _gated_reference(arm, kd, q0, u, h1, limits, phase):
    """DOP853 of the full dynamics (gravity included) with a controller written here from the
    reference functions: zero damping until a sample sees a wall force above 1 N, G(θ) from
    Pinocchio's RNEA at rest sent throughout, the damping saturated net-first within what the
    limits leave beside |G|. The approach starts ``phase`` of a period before the contact."""
    normal = -np.asarray(u, dtype=float)
    p0 = arm.tip_position(q0)
    dq0 = net_motion_velocity(arm, q0, 0.1, Wall(tuple(p0), tuple(normal)))
    start = q0 - dq0 * phase * 1e-3  # the free flight is straight to 1e-9 rad over < 1 ms
    wall = Wall(tuple(p0), tuple(normal))
    state = {"on": False}

    def torque(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        x = float(normal @ (p0 - arm.tip_position(q)))
        if 1e5 * max(x, 0.0) > 1.0:
            state["on"] = True
        g = np.array(
            pin.rnea(arm.model, arm.model.createData(), q, np.zeros(arm.n), np.zeros(arm.n))
        )
        if not state["on"]:
            return np.clip(g, -limits, limits)
        kin = arm.kinematics(q)
        op = operational_inertia(kin.J, kin.H_inv)
        split = scaled_damping_torque(np.asarray(kd), dq, kin.J, op.J_H_pinv, h1, 1.0)
        room = np.maximum(limits - np.abs(g), 1e-9 * limits)
        damping = np.array(saturate_net_first(split.net, split.null, room).command)
        return np.clip(damping + g, -limits, limits)

    return reference_controlled_impact(
        arm, wall, start, dq0, torque, period=1e-3, t_end=0.05, rtol=1e-10, atol=1e-13
    )


@pytest.mark.parametrize(
    ("robot", "h1", "phase"),
    [("panda", 20.0, 0.0), ("panda", 1.0, 0.5), ("paper_3r", 5.0, 0.0)],
)
def test_path_model_matches_an_independent_gated_loop(robot: str, h1: float, phase: float) -> None:
    desc = ROBOTS[robot]
    arm = load_robot(robot, gravity=GRAVITY[robot]).arm
    q0 = onto_contact_point(arm, np.asarray(desc.nominal_q), np.asarray(desc.wall_point))
    u = -np.asarray(desc.wall_normal, dtype=float)
    limits = np.asarray(arm.effort_limits, dtype=float)
    reference = _gated_reference(arm, desc.kd, q0, u, h1, limits, phase)
    conditions = ImpactConditions(
        h1=h1,
        kd=desc.kd,
        torque_limit=tuple(limits),
        contact_phase=phase,
        gravity=tuple(GRAVITY[robot]),
    )
    model = PathImpactModel.for_conditions(arm, q0, u, conditions).simulate(approach_speed=0.1)
    assert model.impact.peak_penetration == pytest.approx(reference.peak_penetration, rel=5e-4)
    always = PathImpactModel.for_conditions(
        arm, q0, u, conditions.with_values(activation="always")
    ).simulate(approach_speed=0.1)
    # the detection delay costs penetration: the gated impact is deeper than the always-on one
    assert model.impact.peak_penetration > always.impact.peak_penetration


def test_activation_changes_at_run_time() -> None:
    """``ros2 param set /impact_controller activation always`` and back: each impact then
    matches the plan for that gate (the gate starts over on the change)."""
    from rclpy.parameter import Parameter

    desc = ROBOTS["paper_3r"]
    rig = _rig("paper_3r", {}, False)
    try:
        peaks = {}
        for gate in ("always", "on_contact"):
            result = rig.controller.set_parameters([Parameter("activation", value=gate)])
            assert result[0].successful, result[0].reason
            plan = rig.plan(desc.wall_point, desc.wall_normal, activation=gate)
            impact = rig.impact(plan.configuration.position, duration=0.1)
            assert plan.predicted_linear_peak_penetration == pytest.approx(
                impact.peak_penetration, rel=TOLERANCE
            )
            peaks[gate] = impact.peak_penetration
    finally:
        rig.close()
    assert peaks["on_contact"] > 1.03 * peaks["always"]  # the paper arm's +5.9 %


def test_closed_gate_sends_the_gravity_compensation() -> None:
    """The controller's command with the gate closed is G(θ) (Pinocchio's RNEA at rest, within
    the limits); open, it is the saturated damping plus G(θ)."""
    from impact_control.law import ImpactControlLaw

    arm = load_robot("panda", gravity=GRAVITY["panda"]).arm
    law = ImpactControlLaw(arm, kd=ROBOTS["panda"].kd, torque_limit=arm.effort_limits.tolist())
    rng = np.random.default_rng(3)
    limits = np.asarray(arm.effort_limits)
    for _ in range(20):
        q = rng.uniform(arm.lower_limits, arm.upper_limits)
        dq = rng.normal(0.0, 0.5, arm.n)
        g = pin.rnea(arm.model, arm.model.createData(), q, np.zeros(arm.n), np.zeros(arm.n))
        out = law.compute(q, dq.tolist(), (0.0, 0.0, 1.0))
        np.testing.assert_allclose(out.command(False), np.clip(g, -limits, limits), atol=1e-9)
        room = np.maximum(limits - np.abs(g), 1e-9 * limits)
        damping = saturate_net_first(out.tau_net, out.tau_null, room).command
        np.testing.assert_allclose(
            out.command(True), np.clip(np.add(damping, g), -limits, limits), atol=1e-9
        )


def test_batch_saturation_matches_the_controllers_function() -> None:
    """The planner's batched net-first saturation against the controller's scalar one, over
    torques and limits from 1e-6 to 1e6 N m and both signs (the finite extremes included)."""
    from impact_dynamics.linear.sampled_simulation import _saturate_net_first_batch

    rng = np.random.default_rng(11)
    k, n = 4000, 7
    magnitude = 10.0 ** rng.uniform(-6, 6, (3, k, n))
    net, null = (
        magnitude[0] * rng.choice((-1, 1), (k, n)),
        magnitude[1] * rng.choice((-1, 1), (k, n)),
    )
    limits = magnitude[2]
    net[0], null[0], limits[0] = 1e300, -1e300, 1e-300  # finite extremes
    batch = _saturate_net_first_batch(net, null, limits)
    for row in range(k):
        scalar = saturate_net_first(net[row].tolist(), null[row].tolist(), limits[row].tolist())
        np.testing.assert_allclose(batch[row], scalar.command, rtol=1e-9, atol=0.0)
    assert np.all(np.abs(batch) <= limits)


@pytest.mark.parametrize("robot", ["paper_3r", "panda"])
def test_gated_batch_peaks_follow_the_path_model(robot: str) -> None:
    """The ``peak_penetration`` criterion's batched model (linearised once, gated, saturated,
    gravity's share of the limits) against the path model at configurations of the planner's
    sweep: within the once-linearised model's own error (< 1 %)."""
    from impact_dynamics.linear.sampled_simulation import BatchGate, peak_penetration_sampled_batch
    from impact_dynamics.planning.planner_choice import impact_planner

    desc = ROBOTS[robot]
    arm = load_robot(robot, gravity=GRAVITY[robot]).arm
    limits = tuple(float(v) for v in arm.effort_limits)
    planner = impact_planner(arm, np.asarray(desc.kd), nominal=np.asarray(desc.nominal_q))
    plan = planner.with_settings(torque_limit=limits).plan(
        desc.wall_point, desc.wall_normal, criterion="peak_penetration", return_sweep=True
    )
    q = plan.sweep.configurations[:: max(1, len(plan.sweep.configurations) // 6)]
    u = -np.asarray(desc.wall_normal, dtype=float)
    for h1 in (1.0, 20.0):
        conditions = ImpactConditions(
            h1=h1, kd=desc.kd, torque_limit=limits, gravity=tuple(GRAVITY[robot])
        )
        kin = [arm.kinematics(row) for row in q]
        batch = peak_penetration_sampled_batch(
            np.array([k.H for k in kin]),
            np.array([k.J for k in kin]),
            u,
            desc.kd,
            h1=h1,
            h2=1.0,
            wall_stiffness=conditions.wall_stiffness,
            approach_speed=0.1,
            period=1e-3,
            gate=BatchGate.for_conditions(conditions, arm.gravity_torques(q)),
        )
        for row, peak in zip(q, batch, strict=True):
            path = PathImpactModel.for_conditions(arm, row, u, conditions).simulate()
            assert peak == pytest.approx(path.impact.peak_penetration, rel=1e-2), (h1, row)


def test_conditions_refuse_bad_values_by_name() -> None:
    for field, value in (
        ("activation", "sometimes"),
        ("contact_phase", 1.0),
        ("contact_phase", -0.1),
        ("h2", -1.0),
        ("wall_stiffness", float("nan")),
        ("control_period", float("inf")),
        ("contact_force_threshold", -1.0),
        ("torque_limit", (1.0, 0.0)),
        ("gravity", (0.0, float("nan"), 0.0)),
    ):
        with pytest.raises(ValueError, match=field):
            ImpactConditions(**{field: value})
    with pytest.raises(ValueError, match="gravity"):  # the arm's gravity must be the record's
        PathImpactModel.for_conditions(
            load_robot("paper_3r").arm,
            np.radians([60.0, -60.0, -60.0]),
            (1.0, 0.0),
            ImpactConditions(kd=(200.0, 150.0, 100.0), gravity=(0.0, -9.81, 0.0)),
        )
