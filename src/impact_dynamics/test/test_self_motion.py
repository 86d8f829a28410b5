"""Tests of the planner's closed-form search (impact_dynamics.planning.closed_form_search), no ROS.

The batch closed forms are checked against Pinocchio and the single-configuration functions;
the search is checked against brute-force grids evaluated by those independent functions.
"""

from __future__ import annotations

import math
import re
import threading

import numpy as np
import pytest

from impact_dynamics import (
    ArmModel,
    ImpactConditions,
    PlanarChain,
    SingularConfigurationError,
    UnreachableError,
    operational_inertia,
    paper,
    predict_impact,
)
from impact_dynamics.linear.sampled_impact import SampledImpactModel
from impact_dynamics.planning import closed_form_search
from impact_dynamics.planning.plan_request import CRITERIA, PlanningError
from impact_dynamics.planning.planner import ImpactPlanner
from impact_dynamics.planning.planner_choice import impact_planner

KD = np.asarray(paper.KD)
KE = paper.WALL_STIFFNESS
V0 = paper.APPROACH_SPEED
#: (contact point [m], outward wall normal) pairs on different parts of the workspace.
CASES = [
    ((1.5, 0.5), (-1.0, 0.0)),
    ((2.2, -0.4), (-0.6, 0.8)),
    ((0.4, 1.1), (0.3, -1.0)),
    ((-1.2, -1.6), (1.0, 1.0)),
]

#: The oracles here model the law on from the first instant (no gate): so do the plans.
ALWAYS = "always"


@pytest.fixture(scope="module")
def planner(arm: ArmModel) -> ImpactPlanner:
    chosen = impact_planner(arm, KD)
    assert chosen.mechanism == "closed_form"  # d = 2, n = 3: the closed form, chosen by the maths
    return chosen


# --- the search against brute force ----------------------------------------------------------
def _brute_force(
    arm: ArmModel, reference, point, normal, per_turn: int, *, linear: bool = False
) -> dict[str, list]:
    """Every criterion on a uniform φ grid, from the 3R inverse kinematics on Table 1's lengths,
    Pinocchio and indices.py; ``peak_penetration`` from the exact single-configuration linear
    model when ``linear`` (the planner's criterion), else eq. 35."""
    geometry = PlanarChain.from_lengths()  # Table 1: (1, 1, 1) m
    u = -np.asarray(normal, float) / np.linalg.norm(normal)
    rows: dict[str, list] = {"phi": [], "branch": [], **{c: [] for c in CRITERIA}}
    for lo, hi in geometry.link_angle_range(np.asarray(point)):
        for phi in np.linspace(lo, hi, max(2, int(per_turn * (hi - lo) / (2 * math.pi)))):
            for branch in (1, -1):
                try:
                    q = geometry.inverse(np.asarray(point), phi, branch)
                except UnreachableError:
                    continue
                if not arm.within_limits(q):
                    continue
                kin = arm.kinematics(q)
                try:
                    ref = reference(kin, u, KD, wall_stiffness=KE, max_condition=1e4)
                except SingularConfigurationError:
                    continue
                a_x, c_x = ref.a_x, ref.c_x
                rows["phi"].append(phi)
                rows["branch"].append(branch)
                for criterion in ("a_x", "k_x_over_m_x", "effective_mass"):
                    rows[criterion].append(getattr(ref, criterion))
                rows["peak_penetration"].append(
                    SampledImpactModel.from_arm(
                        arm, q, u, KD, h1=1.0, h2=1.0, wall_stiffness=KE, period=1e-3
                    )
                    .simulate(approach_speed=V0)
                    .peak_penetration
                    if linear
                    else predict_impact(max(a_x, 0.0), c_x, V0).peak_penetration
                )
    return rows


@pytest.mark.parametrize(("point", "normal"), CASES)
def test_search_finds_the_brute_force_global_optimum(
    arm: ArmModel, reference, planner: ImpactPlanner, point, normal
) -> None:
    fine = _brute_force(arm, reference, point, normal, per_turn=3000)
    # the linear model costs ~1 ms per configuration: a coarser grid of its own
    coarse = _brute_force(arm, reference, point, normal, per_turn=360, linear=True)
    # the indices' criteria (the safe speed needs a force limit: test_safe_speed)
    indices = ((name, c.sense) for name, c in CRITERIA.items() if not c.needs_force_limit)
    for criterion, sense in indices:
        linear = criterion == "peak_penetration"
        grid, per_turn = (coarse, 360) if linear else (fine, 3000)
        plan = planner.plan(
            point, normal, criterion=criterion, activation=ALWAYS, approach_speed=V0
        )
        values = sense * np.asarray(grid[criterion])
        best = int(np.argmax(values))
        got = sense * plan.criterion_value
        # refined to 1e-6 rad: at least as good as every grid sample (the search's batch peaks
        # are Hermite-interpolated, ~1e-7 of the exact ones), and not better than the grid's
        # best by more than the grid's own discretisation error
        assert got >= values[best] - (1e-6 if linear else 1e-9) * abs(values[best]), criterion
        assert got <= values[best] + (2e-3 if linear else 2e-4) * abs(values[best]), criterion
        # the same configuration as the grid's best (unless a second optimum nearly ties)
        rivals = values[np.asarray(grid["branch"]) != grid["branch"][best]]
        if rivals.size == 0 or rivals.max() < values[best] - 1e-3 * abs(values[best]):
            assert plan.branch == grid["branch"][best], criterion
            spacing = 2 * math.pi / per_turn
            dphi = math.remainder(plan.link_angle - grid["phi"][best], 2 * math.pi)
            assert abs(dphi) < 3 * spacing, criterion


def test_refinement_reaches_the_tolerance(planner: ImpactPlanner) -> None:
    point, normal = CASES[0]
    plan = planner.plan(point, normal)
    u = -np.asarray(normal) / np.linalg.norm(normal)
    conditions = ImpactConditions(h1=1.0, wall_stiffness=KE, approach_speed=0.1)
    phi = plan.link_angle + np.linspace(-1e-4, 1e-4, 2001)  # 1e-7 rad spacing
    _, ind, valid = closed_form_search.evaluate(
        planner, np.asarray(point), u, phi, np.full(phi.size, plan.branch), conditions
    )
    assert valid.all()
    assert abs(phi[int(np.argmax(ind.a_x))] - plan.link_angle) <= 1.1e-6
    assert plan.a_x >= ind.a_x.max() - 1e-9


def test_answer_is_on_the_contact_point_with_net_only_approach(
    arm: ArmModel, reference, planner: ImpactPlanner
) -> None:
    point, normal = CASES[1]
    plan = planner.plan(point, normal, approach_speed=0.25, h1=2.0)
    u = -np.asarray(normal) / np.linalg.norm(normal)
    kin = arm.kinematics(plan.q)
    np.testing.assert_allclose(kin.tip, point, atol=1e-12)
    np.testing.assert_allclose(kin.J @ plan.dq, 0.25 * u, atol=1e-12)  # tip moves along u at v0
    op = operational_inertia(kin.J, kin.H_inv)
    np.testing.assert_allclose(plan.dq, op.J_H_pinv @ (0.25 * u), atol=1e-12)
    assert math.copysign(1, plan.q[1]) == plan.branch
    assert plan.link_angle == pytest.approx(math.remainder(plan.q.sum(), 2 * math.pi), abs=1e-12)
    assert plan.wall_angle == pytest.approx(
        math.remainder(plan.link_angle - math.atan2(u[1], u[0]), 2 * math.pi), abs=1e-12
    )
    assert plan.criterion == "a_x" and plan.criterion_value == plan.a_x
    a_x_h1 = reference(kin, u, KD, h1=2.0).a_x
    assert plan.a_x == pytest.approx(a_x_h1, rel=1e-9)
    assert plan.peak_force == pytest.approx(KE * plan.prediction.peak_penetration)
    assert plan.effective_mass <= plan.effective_mass_locked + 1e-12


def test_sweep_holds_the_valid_grid(planner: ImpactPlanner) -> None:
    point, normal = CASES[0]
    plan = planner.plan(point, normal, return_sweep=True)
    sweep = plan.sweep
    assert sweep is not None and sweep.a_x.size > planner.samples / 2
    sizes = {
        a.size
        for a in (
            sweep.link_angle,
            sweep.branch,
            sweep.wall_angle,
            sweep.a_x,
            sweep.k_x_over_m_x,
            sweep.effective_mass,
            sweep.peak_penetration,
        )
    }
    assert len(sizes) == 1
    assert set(np.unique(sweep.branch)) == {1, -1}
    assert plan.a_x >= sweep.a_x.max() - 1e-9
    assert np.all(np.isfinite(sweep.peak_penetration)) and np.all(sweep.effective_mass > 0)
    assert planner.plan(point, normal).sweep is None


def test_concurrent_plans_agree_with_serial_ones(planner: ImpactPlanner) -> None:
    expected = [planner.plan(p, n).q for p, n in CASES]
    results: dict[int, list] = {}

    def work(k: int) -> None:
        results[k] = [planner.plan(p, n).q for p, n in CASES for _ in range(3)]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for got in results.values():
        for i, q in enumerate(got):
            np.testing.assert_array_equal(q, expected[i // 3])


# --- bad input -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"wall_normal": (0.0, 0.0, 0.0)}, "wall_normal must be non-zero"),
        ({"wall_normal": (math.nan, 1.0, 0.0)}, "wall_normal must be finite"),
        ({"wall_normal": (1.0, 0.0, 0.5)}, "x-y plane"),
        ({"contact_point": (5.0, 0.0, 0.0)}, "unreachable"),
        ({"contact_point": (1.0, math.inf, 0.0)}, "contact_point must be finite"),
        ({"contact_point": (1.0, 0.0, 0.2)}, "x-y plane"),
        ({"criterion": "max_force"}, "unknown 'max_force'"),
        ({"approach_speed": -0.1}, "approach_speed must be in [0, 100]"),
        ({"approach_speed": 1e308}, "approach_speed must be in [0, 100]"),
        ({"contact_point": (1e308, 1e308, 0.0)}, "contact_point coordinates must be in"),
        ({"approach_speed": math.nan}, "approach_speed must be finite"),
        ({"h1": 0.0}, "h1 must be in [1e-06, 1000]"),
        ({"wall_stiffness": -1.0}, "wall_stiffness must be in [1, 1e+10]"),
    ],
)
def test_bad_requests_raise_planning_error_naming_the_field(
    planner: ImpactPlanner, kwargs: dict, words: str
) -> None:
    request = {"contact_point": (1.5, 0.5, 0.0), "wall_normal": (-1.0, 0.0, 0.0), **kwargs}
    with pytest.raises(PlanningError, match=re.escape(words)):
        planner.plan(request.pop("contact_point"), request.pop("wall_normal"), **request)


def test_empty_criterion_means_a_x(planner: ImpactPlanner) -> None:
    point, normal = CASES[0]
    assert planner.plan(point, normal, criterion="").criterion == "a_x"


def test_planner_refuses_bad_settings(arm: ArmModel) -> None:
    with pytest.raises(ValueError, match="kd"):
        impact_planner(arm, [200.0, -1.0, 100.0])
    with pytest.raises(ValueError, match="samples"):
        impact_planner(arm, KD, samples=3)
    with pytest.raises(ValueError, match="samples"):  # a changed setting is checked too
        impact_planner(arm, KD).with_settings(samples=3)


def test_a_conditions_record_plans_as_its_fields_and_its_controller(
    arm: ArmModel, planner: ImpactPlanner
) -> None:
    """``plan_for`` (the study's entry: one record of the impact's conditions) gives the plan
    that the same numbers give by name, and a record with its own K_D and torque limits the
    plan of a planner built with them; a record of another gravity is refused."""
    point, normal = CASES[1]
    by_name = planner.plan(point, normal, approach_speed=0.25, h1=2.0, h2=0.5, force_limit=90.0)
    record = ImpactConditions(h1=2.0, approach_speed=0.25, h2=0.5, force_limit=90.0)
    by_record = planner.plan_for(point, normal, record)
    np.testing.assert_array_equal(by_record.q, by_name.q)
    assert by_record.linear.peak_penetration == by_name.linear.peak_penetration
    assert by_record.safe_speed == by_name.safe_speed
    own = {"kd": tuple(2.0 * KD), "torque_limit": (40.0, 30.0, 20.0)}
    built = impact_planner(arm, 2.0 * KD).with_settings(torque_limit=own["torque_limit"])
    expected = built.plan(point, normal, criterion="peak_penetration")
    paper_record = ImpactConditions(**own)  # the paper's h1, h2, K_e and v0
    answer = planner.plan_for(point, normal, paper_record, criterion="peak_penetration")
    np.testing.assert_array_equal(answer.q, expected.q)
    assert answer.linear.peak_penetration == expected.linear.peak_penetration
    with pytest.raises(PlanningError, match="gravity"):
        planner.plan_for(point, normal, record.with_values(gravity=(0.0, -9.81, 0.0)))
