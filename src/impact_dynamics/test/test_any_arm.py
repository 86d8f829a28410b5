"""Any serial arm (issue 16): robot descriptions, batched chain dynamics, n-D indices and law,
and the n-joint self-motion planner, without ROS.

Each algorithm is checked against an independent one: the batched chain against Pinocchio's
``crba`` and frame Jacobian; the n-D indices and damping cycle against the paper arm's planar
closed forms and the single-configuration reference functions; the planner on the planar 4R
against a dense grid of its two-parameter self-motion (closed-form inverse kinematics, the planar
closed-form dynamics), and on the Panda against a much longer search and a large random sample.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from impact_dynamics import (
    ArmModel,
    ImpactConditions,
    damping_map,
    effective_damping,
    effective_mass_free,
    effective_mass_locked,
    operational_inertia,
    predict_impact,
    split_net_null,
)
from impact_dynamics.law.closed_form_2d import damping_cycle_2d
from impact_dynamics.law.damping_nd import damping_cycle
from impact_dynamics.measures.indices import indices_batch
from impact_dynamics.measures.task_indices import impact_indices
from impact_dynamics.model.planar_chain import PlanarChain
from impact_dynamics.model.robots import ROBOTS, detect_task_axes, load_robot
from impact_dynamics.model.serial_chain import SerialChain
from impact_dynamics.planning.chain_search import project, score, start_configurations
from impact_dynamics.planning.plan_request import CRITERIA, PlanningError, check_request
from impact_dynamics.planning.planner import ImpactPlanner
from impact_dynamics.planning.planner_choice import impact_planner

KE = 1e5
V0 = 0.1
PANDA_POINT = (0.5, 0.0, 0.2)
TABLE_NORMAL = (0.0, 0.0, 1.0)

#: The oracles here model the law on from the first instant (no gate): so do the plans.
ALWAYS = "always"


@pytest.fixture(scope="module")
def robots() -> dict:
    return {name: load_robot(name) for name in ROBOTS}


# --- descriptions ----------------------------------------------------------------------------
def test_every_robot_loads_with_its_description(robots: dict) -> None:
    for name, loaded in robots.items():
        arm, desc = loaded.arm, loaded.description
        assert arm.n == len(desc.nominal_q) == len(desc.kd), name
        assert arm.task_axes == desc.task_axes
        assert arm.within_limits(np.asarray(desc.nominal_q)), name
        assert len(desc.wall_point) == len(desc.wall_normal) == arm.m
    assert robots["panda"].arm.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert robots["panda"].arm.model.frames[robots["panda"].arm.tip_frame_id].name == (
        "panda_hand_tcp"
    )
    # the 4R's nominal configuration touches its default wall point
    four = robots["planar_4r"]
    np.testing.assert_allclose(
        four.arm.tip_position(np.asarray(four.description.nominal_q)),
        four.description.wall_point,
        atol=1e-12,
    )


def test_paper_arm_is_the_arm_the_suite_always_loaded(robots: dict) -> None:
    loaded = robots["paper_3r"]
    assert loaded.is_paper_arm
    reference = ArmModel()
    assert loaded.arm.urdf_path == reference.urdf_path
    q = np.radians([60.0, -60.0, -60.0])
    np.testing.assert_array_equal(loaded.arm.mass_matrix(q), reference.mass_matrix(q))


def test_panda_ready_pose_matches_franka(robots: dict) -> None:
    """Franka documents the ready pose's TCP at about (0.307, 0, 0.487) m, pointing down."""
    arm = robots["panda"].arm
    q = np.asarray(ROBOTS["panda"].nominal_q)
    np.testing.assert_allclose(arm.tip_position(q), (0.3069, 0.0, 0.4869), atol=5e-4)
    pin.framesForwardKinematics(arm.model, arm.data, q)
    np.testing.assert_allclose(
        arm.data.oMf[arm.tip_frame_id].rotation @ [0, 0, 1], (0, 0, -1), atol=1e-9
    )
    lower, upper = arm.lower_limits, arm.upper_limits
    assert lower[3] == pytest.approx(-3.0718) and upper[3] == pytest.approx(-0.0698)
    assert arm.effort_limits.tolist() == [87.0] * 4 + [12.0] * 3


def test_custom_urdf_detects_planar_and_spatial(tmp_path: Path, robots: dict) -> None:
    copy = tmp_path / "copy_of_panda.urdf"
    shutil.copyfile(robots["panda"].arm.urdf_path, copy)
    custom = load_robot("paper_3r", urdf_path=copy, tip_frame="panda_hand_tcp")
    assert custom.custom and not custom.is_paper_arm
    assert custom.arm.task_axes == (0, 1, 2)
    assert len(custom.description.nominal_q) == 7
    planar = load_robot(urdf_path=robots["planar_4r"].arm.urdf_path)
    assert planar.arm.task_axes == (0, 1) == detect_task_axes(planar.arm)
    with pytest.raises(ValueError, match="robot must be one of"):
        load_robot("kuka")
    with pytest.raises(ValueError, match="not in"):
        load_robot("panda", tip_frame="no_such_frame")


# --- batched chain ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(ROBOTS))
def test_serial_chain_matches_pinocchio(robots: dict, name: str) -> None:
    arm = robots[name].arm
    chain = SerialChain.from_arm(arm)
    q = np.random.default_rng(5).uniform(arm.lower_limits, arm.upper_limits, (25, arm.n))
    H, tip, J = chain.dynamics(q)
    tip2, J2 = chain.tip_and_jacobian(q)
    for i in range(q.shape[0]):
        kin = arm.kinematics(q[i])
        np.testing.assert_allclose(H[i], kin.H, atol=1e-12)
        np.testing.assert_allclose(J[i], kin.J, atol=1e-12)
        np.testing.assert_allclose(J2[i], kin.J, atol=1e-12)
        np.testing.assert_allclose(tip[i], kin.tip, atol=1e-12)
        np.testing.assert_allclose(tip2[i], kin.tip, atol=1e-12)


# --- n-D indices and damping cycle -----------------------------------------------------------
def test_nd_indices_agree_with_planar_closed_forms(robots: dict) -> None:
    arm = robots["paper_3r"].arm
    kd = np.asarray(ROBOTS["paper_3r"].kd)
    rng = np.random.default_rng(2)
    q = rng.uniform(-2.5, 2.5, (40, 3))
    q[:, 1] = np.copysign(np.maximum(np.abs(q[:, 1]), 0.3), q[:, 1])
    u = np.array([math.cos(2.1), math.sin(2.1)])
    H, J, _ = PlanarChain.from_arm(arm).kinematics_batch(q)
    planar = indices_batch(H, J, u, kd, ImpactConditions(1.3, KE, V0))
    nd = indices_batch(H, J, u, kd, ImpactConditions(1.3, KE, V0), closed_form=False)
    for name in ("a_x", "c_x", "effective_mass", "effective_mass_locked", "k_x_over_m_x"):
        np.testing.assert_allclose(getattr(nd, name), getattr(planar, name), rtol=1e-9)
    np.testing.assert_allclose(nd.peak_penetration, planar.peak_penetration, rtol=1e-8)
    np.testing.assert_allclose(nd.condition, planar.condition, rtol=1e-6)
    for i in range(0, 40, 7):
        kin = arm.kinematics(q[i])
        single = impact_indices(kin.J, kin.H_inv, u, kd, ImpactConditions(1.3, KE, V0))
        assert single.a_x == pytest.approx(planar.a_x[i], rel=1e-9)
        assert single.effective_mass == pytest.approx(planar.effective_mass[i], rel=1e-9)
        assert single.prediction.peak_penetration == pytest.approx(
            planar.peak_penetration[i], rel=1e-8
        )


def test_nd_indices_on_the_panda_match_reference_functions(robots: dict) -> None:
    arm = robots["panda"].arm
    kd = np.asarray(ROBOTS["panda"].kd)
    q = np.random.default_rng(8).uniform(arm.lower_limits, arm.upper_limits, (12, 7))
    u = np.array([0.2, -0.3, -0.9]) / np.linalg.norm([0.2, -0.3, -0.9])
    H, _, J = SerialChain.from_arm(arm).dynamics(q)
    nd = indices_batch(H, J, u, kd, ImpactConditions(1.0, KE, V0), closed_form=False)
    for i in range(q.shape[0]):
        kin = arm.kinematics(q[i])
        op = operational_inertia(kin.J, kin.H_inv)
        a_x = effective_damping(damping_map(kin.J, kin.H_inv, kd, op.J_H_pinv), u)
        assert nd.a_x[i] == pytest.approx(a_x, rel=1e-8)
        assert nd.effective_mass[i] == pytest.approx(effective_mass_free(op.M_inv, u), rel=1e-8)
        assert nd.effective_mass_locked[i] == pytest.approx(
            effective_mass_locked(op.M, u), rel=1e-8
        )


def test_damping_cycle_nd_agrees_with_the_2d_closed_form(robots: dict) -> None:
    arm = robots["paper_3r"].arm
    kd = np.asarray(ROBOTS["paper_3r"].kd)
    rng = np.random.default_rng(4)
    for _ in range(30):
        q = rng.uniform(-2.5, 2.5, 3)
        q[1] = math.copysign(max(abs(q[1]), 0.3), q[1])
        dq = rng.normal(0.0, 1.0, 3)
        kin = arm.kinematics(q)
        u = rng.normal(size=2)
        u /= np.linalg.norm(u)
        ref = damping_cycle_2d(kin.J.tolist(), kin.H_inv.tolist(), kd, dq, 1.7, 0.4, tuple(u))
        got = damping_cycle(kin.J, kin.H_inv, kd, dq, 1.7, 0.4, u)
        np.testing.assert_allclose(got.net, ref.net, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(got.null, ref.null, rtol=1e-9, atol=1e-12)
        for name in ("a_x", "effective_mass", "effective_mass_locked", "condition"):
            assert getattr(got, name) == pytest.approx(getattr(ref, name), rel=1e-9)
        assert got.damped == ref.damped


def test_damping_cycle_on_the_panda_splits_like_the_reference(robots: dict) -> None:
    arm = robots["panda"].arm
    kd = np.asarray(ROBOTS["panda"].kd)
    rng = np.random.default_rng(6)
    for _ in range(10):
        q = rng.uniform(arm.lower_limits, arm.upper_limits)
        dq = rng.normal(0.0, 0.5, 7)
        kin = arm.kinematics(q)
        op = operational_inertia(kin.J, kin.H_inv)
        split = split_net_null(-kd * dq, kin.J, op.J_H_pinv)
        u = np.array([0.0, 0.0, -1.0])
        got = damping_cycle(kin.J, kin.H_inv, kd, dq, 2.0, 0.5, u)
        np.testing.assert_allclose(got.net, 2.0 * split.net, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(got.null, 0.5 * split.null, rtol=1e-8, atol=1e-12)
        # the null part gives no tip acceleration: J H⁻¹ τ_null = 0
        np.testing.assert_allclose(kin.J @ kin.H_inv @ np.asarray(got.null), 0.0, atol=1e-9)
        a_x = effective_damping(damping_map(kin.J, kin.H_inv, kd, op.J_H_pinv, 2.0), u)
        assert got.a_x == pytest.approx(a_x, rel=1e-8)


# --- the planner on the planar 4R against a dense grid ----------------------------------------
def _grid_4r(arm: ArmModel, point: np.ndarray, u: np.ndarray, kd: np.ndarray, count: int):
    """Every valid configuration of a (q1, φ) grid × both elbow branches of the middle 2R,
    by closed-form inverse kinematics; indices by PlanarChain + indices_batch."""
    chain = PlanarChain.from_arm(arm)
    l1, l2, l3 = chain.link_lengths
    l4 = chain.tip_length
    q1, phi = np.meshgrid(
        np.linspace(-math.pi, math.pi, count), np.linspace(-math.pi, math.pi, count)
    )
    q1, phi = q1.ravel(), phi.ravel()
    configurations = []
    for branch in (1.0, -1.0):
        elbow = np.stack((l1 * np.cos(q1), l1 * np.sin(q1)), axis=1)
        wrist = point - l4 * np.stack((np.cos(phi), np.sin(phi)), axis=1)
        d = wrist - elbow
        c3 = (np.sum(d * d, axis=1) - l2 * l2 - l3 * l3) / (2 * l2 * l3)
        ok = np.abs(c3) <= 1.0
        q3 = branch * np.arccos(np.clip(c3, -1, 1))
        a2 = np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(l3 * np.sin(q3), l2 + l3 * np.cos(q3))
        q2 = np.remainder(a2 - q1 + math.pi, 2 * math.pi) - math.pi
        q4 = np.remainder(phi - q1 - q2 - q3 + math.pi, 2 * math.pi) - math.pi
        configurations.append(np.stack((q1, q2, q3, q4), axis=1)[ok])
    q = np.concatenate(configurations)
    margin = 0.1  # the planner's LIMIT_MARGIN
    q = q[np.all((q >= arm.lower_limits + margin) & (q <= arm.upper_limits - margin), axis=1)]
    H, J, tip = chain.kinematics_batch(q)
    np.testing.assert_allclose(tip, np.broadcast_to(point, tip.shape), atol=1e-9)
    ind = indices_batch(H, J, u, kd, ImpactConditions(1.0, KE, V0))
    valid = ind.condition <= 1e4
    return q[valid], ind, valid


@pytest.mark.parametrize(
    ("point", "normal"),
    [((1.6, 0.0), (-1.0, 0.0)), ((0.9, 1.1), (-0.6, -0.8)), ((-1.2, 0.5), (1.0, 0.0))],
)
# the indices' criteria (the safe speed needs a force limit: test_safe_speed)
@pytest.mark.parametrize("criterion", [c for c in CRITERIA if not CRITERIA[c].needs_force_limit])
def test_4r_planner_within_half_a_percent_of_a_dense_grid(
    robots: dict, point, normal, criterion: str
) -> None:
    loaded = robots["planar_4r"]
    arm, kd = loaded.arm, np.asarray(loaded.description.kd)
    planner = impact_planner(arm, kd, nominal=np.asarray(loaded.description.nominal_q))
    assert planner.mechanism == "searched"  # r = 2
    plan = planner.plan((*point, 0.0), (*normal, 0.0), criterion=criterion, activation=ALWAYS)
    u = -np.asarray(normal) / np.linalg.norm(normal)
    _, ind, valid = _grid_4r(arm, np.asarray(point), u, kd, 500)
    values = getattr(ind, criterion)[valid]
    if CRITERIA[criterion].sense > 0:
        best = float(np.max(values))
        assert plan.criterion_value >= best * (1 - 0.005), (plan.criterion_value, best)
    else:
        best = float(np.min(values))
        assert plan.criterion_value <= best * (1 + 0.005), (plan.criterion_value, best)
    assert arm.within_limits(plan.q)
    assert np.all(plan.q >= arm.lower_limits + 0.1 - 1e-12)
    assert np.all(plan.q <= arm.upper_limits - 0.1 + 1e-12)
    assert np.linalg.norm(arm.tip_position(plan.q) - point) <= 1e-9
    assert plan.local_optima >= 1


# --- the planner on the Panda ----------------------------------------------------------------
@pytest.fixture(scope="module")
def panda_planner(robots: dict) -> ImpactPlanner:
    loaded = robots["panda"]
    planner = impact_planner(
        loaded.arm,
        np.asarray(loaded.description.kd),
        nominal=np.asarray(loaded.description.nominal_q),
    )
    assert planner.mechanism == "searched"  # r = 4
    return planner


def test_panda_plan_of_the_done_when_case(robots: dict, panda_planner: ImpactPlanner) -> None:
    arm = robots["panda"].arm
    plan = panda_planner.plan(PANDA_POINT, TABLE_NORMAL)
    assert plan.q.shape == (7,)
    assert arm.within_limits(plan.q)
    assert np.linalg.norm(arm.tip_position(plan.q) - PANDA_POINT) <= 1e-3
    assert plan.tip_error <= 1e-9
    assert plan.a_x > 0
    expected = predict_impact(plan.a_x, plan.c_x, V0)
    assert plan.prediction.peak_penetration == pytest.approx(expected.peak_penetration)
    assert plan.local_optima >= 1 and len(plan.optima) == plan.local_optima
    # net-only approach: J θ̇ = v₀ u with u = −n
    np.testing.assert_allclose(arm.jacobian(plan.q) @ plan.dq, (0, 0, -V0), atol=1e-12)
    # the nominal configuration's IK solution is worse than the optimum
    nominal_q = np.asarray(ROBOTS["panda"].nominal_q)[None]
    nominal = project(panda_planner, nominal_q, np.asarray(PANDA_POINT))[0]
    kin = arm.kinematics(nominal[0])
    a_nominal = impact_indices(kin.J, kin.H_inv, (0, 0, -1), ROBOTS["panda"].kd).a_x
    assert plan.a_x > a_nominal


@pytest.mark.parametrize(
    ("point", "normal"),
    [(PANDA_POINT, TABLE_NORMAL), ((0.4, 0.3, 0.1), TABLE_NORMAL), ((0.3, 0.1, 0.5), (-1, 0, 0))],
)
@pytest.mark.parametrize("criterion", ["a_x", "peak_penetration"])
def test_panda_planner_covers_a_much_longer_search(
    robots: dict, panda_planner: ImpactPlanner, point, normal, criterion: str
) -> None:
    """Within 0.5 % of the same search with 4× the starts, 4× the seeds and 6× the ascent
    iterations, and never worse than the best of its own 1024 projected samples."""
    arm = robots["panda"].arm
    plan = panda_planner.plan(point, normal, criterion=criterion, activation=ALWAYS)
    longer = impact_planner(
        arm,
        np.asarray(ROBOTS["panda"].kd),
        starts=4096,
        refine=64,
        iterations=60,
        polish=8,
        seed=7,
    ).plan(point, normal, criterion=criterion, activation=ALWAYS)
    sign = CRITERIA[criterion].sense
    assert sign * plan.criterion_value >= sign * longer.criterion_value - 0.005 * abs(
        longer.criterion_value
    ), (plan.criterion_value, longer.criterion_value)
    u = -np.asarray(normal, float) / np.linalg.norm(normal)
    conditions = ImpactConditions(1.0, KE, V0)
    starts = start_configurations(panda_planner, 4096)
    q, err = project(panda_planner, starts, np.asarray(point, float))
    sampled = score(panda_planner, q[err <= 1e-9], u, criterion, conditions)
    assert sign * plan.criterion_value >= float(np.max(sampled)) - 1e-12


def test_request_checks_name_the_field() -> None:
    with pytest.raises(PlanningError, match="criterion"):
        check_request(PANDA_POINT, TABLE_NORMAL, "speed", 0.1, 1.0, KE, 3)
    with pytest.raises(PlanningError, match="wall_normal must be non-zero"):
        check_request(PANDA_POINT, (0, 0, 0), "", 0.1, 1.0, KE, 3)
    with pytest.raises(PlanningError, match="x-y plane"):
        check_request((1.0, 0.0, 0.3), (-1, 0, 0), "", 0.1, 1.0, KE, 2)
    with pytest.raises(PlanningError, match="3-D"):
        check_request((0.5, 0.0), (0, 1), "", 0.1, 1.0, KE, 3)
    with pytest.raises(PlanningError, match="approach_speed"):
        check_request(PANDA_POINT, TABLE_NORMAL, "", math.inf, 1.0, KE, 3)
    point, u = check_request(PANDA_POINT, (0, 0, 5.0), "", 0.1, 1.0, KE, 3)
    np.testing.assert_allclose(point, PANDA_POINT)
    np.testing.assert_allclose(u, (0, 0, -1))


def test_unreachable_point_is_refused(panda_planner: ImpactPlanner) -> None:
    with pytest.raises(PlanningError, match="unreachable"):
        panda_planner.plan((2.0, 0.0, 0.3), TABLE_NORMAL)


def test_paper_arm_planner_is_unchanged(robots: dict) -> None:
    """The paper's arm keeps its grid search; the n-joint planner agrees with it there."""
    arm = robots["paper_3r"].arm
    kd = ROBOTS["paper_3r"].kd
    grid = impact_planner(arm, np.asarray(kd)).plan((2.0, 0.0), (-1.0, 0.0))
    searched = impact_planner(arm, np.asarray(kd), mechanism="searched")
    nd = searched.plan((2.0, 0.0, 0.0), (-1.0, 0.0, 0.0))
    assert grid.branch != 0 and nd.branch == 0  # the closed form's answer, and the search's
    assert nd.a_x == pytest.approx(grid.a_x, rel=1e-6)


def test_closed_form_3x3_inverse_and_condition_match_numpy() -> None:
    from impact_dynamics.law.damping_nd import _inverse_sym3

    rng = np.random.default_rng(12)
    for scale in (1.0, 1e-3, 1e-6, 1e-9):
        for _ in range(20):
            R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
            eig = np.array([1.0, rng.uniform(0.1, 1.0), scale])
            A = (R * eig) @ R.T
            M, condition, lam_max = _inverse_sym3(A.tolist(), 1e8)
            assert condition == pytest.approx(np.linalg.cond(A), rel=1e-5)
            assert lam_max == pytest.approx(1.0, rel=1e-7)
            damped = np.linalg.inv(A + (1e-8 * np.eye(3) if condition > 1e8 else 0.0))
            np.testing.assert_allclose(M, damped, rtol=1e-6 if scale > 1e-9 else 1e-3)


def _same(a: object, b: object) -> bool:
    """Field for field, to the bit (NaN equal to NaN): two plans, or any of their values."""
    import dataclasses

    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(
            _same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        return math.isnan(b)
    return a == b


@pytest.mark.parametrize(
    ("robot", "mechanism", "point", "normals"),
    [
        ("panda", "searched", PANDA_POINT, (TABLE_NORMAL, (0.0, 0.6, 0.8))),
        ("planar_4r", "searched", (1.5, 0.4), ((-1.0, 0.0), (-0.8, -0.6))),
        ("paper_3r", "traced", (1.5, 0.5), ((-1.0, 0.0), (-0.8, -0.6))),
    ],
)
def test_plans_sharing_a_point_memo_are_the_plans_made_without(
    robots: dict, robot: str, mechanism: str, point: tuple, normals: tuple
) -> None:
    """A study case's plans at one point with a PointMemo: each criterion's plan, and a plan
    for another wall at the same point, is the plan made without the memo, to the bit; the
    memo served what they share (the starts on the point, or the traced curves; and a_x's
    screening and first polish, which peak_penetration climbs first) and nothing of another
    wall's search."""
    from impact_dynamics.planning.point_memo import PointMemo

    loaded = robots[robot]
    planner = impact_planner(
        loaded.arm,
        np.asarray(loaded.description.kd),
        nominal=np.asarray(loaded.description.nominal_q),
        mechanism=mechanism,
        starts=64,
    )
    first, other = normals
    requests = [(first, "a_x"), (first, "peak_penetration"), (other, "peak_penetration")]
    memo = PointMemo()
    hits = []
    for normal, criterion in requests:
        shared = planner.plan(point, normal, criterion=criterion, memo=memo)
        alone = planner.plan(point, normal, criterion=criterion)
        assert _same(shared, alone), (normal, criterion)
        hits.append(memo.hits)
    if mechanism == "searched":
        # peak_penetration takes a_x's starts, screening and first Newton steps; the other
        # wall the starts only
        assert hits == [0, 3, 4]
    else:  # the traced curves do not depend on the wall or the criterion
        assert hits == [0, 1, 2]
