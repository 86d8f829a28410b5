"""The traced self-motion of any r = 1 arm (impact_dynamics.planning.traced_self_motion), no ROS.

Two oracles (issue 23):

- on the paper's planar 3R arm the closed-form mechanism (:mod:`.closed_form_search`: the IK's
  two elbow branches over every reachable φ) is an independent implementation of the same
  global search; the generic tracer, on Pinocchio-read kinematics only, must find its optimum
  (criterion and configuration) to tight tolerance;
- on a spatial 4R with a 3-D task (r = 1, no closed form; its URDF is written here) a dense
  brute force on Pinocchio's own kinematics and the single-configuration indices — the base
  joint on a fine grid, the other three solved for the contact point by Newton from many starts
  — must not beat the tracer by more than 0.1 %.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from impact_dynamics import ArmModel, ImpactConditions, paper
from impact_dynamics.law.operational import SingularConfigurationError
from impact_dynamics.measures.task_indices import impact_indices
from impact_dynamics.model.robots import load_robot
from impact_dynamics.planning.planner import ImpactPlanner
from impact_dynamics.planning.planner_choice import impact_planner
from impact_dynamics.planning.traced_self_motion import DEFAULT_CURVE_TOLERANCE, curves

#: Relative gap allowed against the brute force.
GAP = 1e-3
#: The paper arm's (contact point [m], outward wall normal) pairs (as in test_self_motion).
PAPER_CASES = [
    ((1.5, 0.5), (-1.0, 0.0)),
    ((2.2, -0.4), (-0.6, 0.8)),
    ((0.4, 1.1), (0.3, -1.0)),
    ((-1.2, -1.6), (1.0, 1.0)),
]


def spatial_4r_urdf(path: Path) -> Path:
    """A spatial 4R (yaw, pitch, pitch, roll; the tip off the last axis) [m, kg]."""

    def link(name: str, mass: float, length: float) -> str:
        side = mass * length**2 / 12 + 1e-3
        return (
            f'<link name="{name}"><inertial><origin xyz="0 0 {length / 2}"/>'
            f'<mass value="{mass}"/><inertia ixx="{side}" ixy="0" ixz="0" iyy="{side}" '
            f'iyz="0" izz="0.002"/></inertial></link>\n'
        )

    def joint(name: str, parent: str, child: str, xyz: str, axis: str) -> str:
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/>'
            f'<limit lower="-2.8" upper="2.8" effort="100" velocity="5"/></joint>\n'
        )

    text = (
        '<?xml version="1.0"?>\n<robot name="spatial_4r">\n<link name="base"/>\n'
        + link("l1", 3.0, 0.3)
        + link("l2", 2.0, 0.45)
        + link("l3", 1.5, 0.4)
        + link("l4", 0.8, 0.25)
        + joint("joint1", "base", "l1", "0 0 0.1", "0 0 1")
        + joint("joint2", "l1", "l2", "0 0 0.3", "0 1 0")
        + joint("joint3", "l2", "l3", "0 0 0.45", "0 1 0")
        + joint("joint4", "l3", "l4", "0 0 0.4", "1 0 0")
        + '<link name="tip"/>\n<joint name="tip_joint" type="fixed"><parent link="l4"/>'
        '<child link="tip"/><origin xyz="0 0.05 0.25"/></joint>\n</robot>\n'
    )
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def spatial_arm(tmp_path_factory: pytest.TempPathFactory) -> ArmModel:
    urdf = spatial_4r_urdf(tmp_path_factory.mktemp("spatial_4r") / "spatial_4r.urdf")
    return ArmModel(urdf, tip_frame="tip", task_axes=(0, 1, 2))


@pytest.fixture(scope="module")
def paper_planners(arm: ArmModel) -> tuple[ImpactPlanner, ImpactPlanner]:
    """The paper arm's closed form (the oracle) and its traced curves, forced."""
    kd = np.asarray(paper.KD)
    closed = impact_planner(arm, kd, mechanism="closed_form")
    traced = impact_planner(
        arm, kd, mechanism="traced", limit_margin=0.0, tolerance=DEFAULT_CURVE_TOLERANCE
    )
    return closed, traced


@pytest.mark.parametrize(("point", "normal"), PAPER_CASES)
@pytest.mark.parametrize("criterion", ["a_x", "peak_penetration"])
def test_tracer_finds_the_closed_form_optimum_on_the_paper_arm(
    paper_planners: tuple, point, normal, criterion: str
) -> None:
    closed, traced = paper_planners
    expected = closed.plan(point, normal, criterion=criterion)
    plan = traced.plan(point, normal, criterion=criterion)
    assert plan.criterion_value == pytest.approx(expected.criterion_value, rel=1e-9)
    assert plan.a_x == pytest.approx(expected.a_x, rel=1e-9 if criterion == "a_x" else 1e-6)
    np.testing.assert_allclose(plan.q, expected.q, atol=1e-5)
    assert plan.tip_error <= 1e-9 and plan.curves >= 1


def test_other_criteria_match_the_closed_form(paper_planners: tuple) -> None:
    closed, traced = paper_planners
    point, normal = PAPER_CASES[2]
    for criterion in ("k_x_over_m_x", "effective_mass"):
        expected = closed.plan(point, normal, criterion=criterion)
        plan = traced.plan(point, normal, criterion=criterion)
        assert plan.criterion_value == pytest.approx(expected.criterion_value, rel=1e-9)
        np.testing.assert_allclose(plan.q, expected.q, atol=1e-5)


def test_traced_curves_stay_on_the_point_and_are_continuous(paper_planners: tuple) -> None:
    _, traced = paper_planners
    point = np.asarray(PAPER_CASES[2][0])
    traced_curves, on_point = curves(traced, point)
    assert on_point > 0 and len(traced_curves) >= 1
    lower, upper = np.asarray(traced.lower_limits), np.asarray(traced.upper_limits)
    for curve in traced_curves:
        tip, _ = traced.chain.tip_and_jacobian(curve.q)
        assert np.max(np.linalg.norm(tip - point, axis=1)) <= 1e-9
        assert np.all(curve.q >= lower - 1e-12) and np.all(curve.q <= upper + 1e-12)
        gaps = np.linalg.norm(np.diff(curve.q, axis=0), axis=1)
        assert np.max(gaps) <= 1.5 * traced.step
        if curve.closed:
            assert np.linalg.norm(curve.q[0] - curve.q[-1]) <= 1.5 * traced.step


def _solve(arm: ArmModel, q: np.ndarray, free: list[int], point: np.ndarray) -> np.ndarray | None:
    """Newton steps on the joints ``free`` (as many as task axes) from q until tip(q) = p;
    None when they do not converge (Pinocchio's tip and Jacobian)."""
    q = q.copy()
    for _ in range(30):
        e = point - arm.tip_position(q)
        if np.linalg.norm(e) <= 1e-12:
            return q
        step = np.linalg.lstsq(arm.jacobian(q)[:, free], e, rcond=None)[0]
        q[free] += step * min(1.0, 0.5 / max(np.max(np.abs(step)), 1e-300))
    return q if np.linalg.norm(point - arm.tip_position(q)) <= 1e-10 else None


def brute_force_best(
    arm: ArmModel,
    kd: np.ndarray,
    point: np.ndarray,
    u: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
    criterion: str,
    grid: int = 361,
) -> float:
    """The best ``criterion`` over S(p) by brute force on Pinocchio, from its candidates:

    - inside: θ₁ on a ``grid`` over its range; at each value θ₂..θ₄ solved by Newton from the
      previous value's solutions and fresh seeded random starts;
    - the ends of the arcs: each joint on each of its limits, the other three solved from many
      random starts.

    The indices at each solution inside the limits by :func:`impact_indices`.
    """
    lower, upper = limits
    rng = np.random.default_rng(11)
    n = lower.size
    found: list[np.ndarray] = []
    previous: list[np.ndarray] = []
    for q1 in np.linspace(lower[0], upper[0], grid):
        starts = [np.concatenate(([q1], q[1:])) for q in previous]
        starts += [np.concatenate(([q1], r)) for r in rng.uniform(lower[1:], upper[1:], (4, 3))]
        previous = []
        for q0 in starts:
            q = _solve(arm, q0, [1, 2, 3], point)
            inside = q is not None and np.all(q >= lower) and np.all(q <= upper)
            if inside and all(np.linalg.norm(q - other) > 1e-6 for other in previous):
                previous.append(q)
        found += previous
    for j in range(n):
        free = [k for k in range(n) if k != j]
        for bound in (lower[j], upper[j]):
            for q0 in rng.uniform(lower, upper, (48, n)):
                q0[j] = bound
                q = _solve(arm, q0, free, point)
                if q is not None and np.all(q >= lower) and np.all(q <= upper):
                    found.append(q)
    sign = 1.0 if criterion != "effective_mass" else -1.0
    best = -np.inf
    for q in found:
        kin = arm.kinematics(q)
        try:
            ind = impact_indices(kin.J, kin.H_inv, u, kd, ImpactConditions(), max_condition=1e4)
        except SingularConfigurationError:
            continue
        best = max(best, sign * getattr(ind, criterion))
    return sign * best


@pytest.mark.parametrize(
    ("point", "normal", "criterion"),
    [
        ((0.35, 0.2, 0.7), (0.0, 0.0, 1.0), "a_x"),
        ((0.5, -0.1, 0.4), (0.3, -0.2, 1.0), "a_x"),
        ((0.1, 0.4, 1.0), (1.0, 0.0, 0.0), "k_x_over_m_x"),
    ],
)
def test_tracer_on_a_spatial_4r_beats_a_dense_brute_force(
    spatial_arm: ArmModel, point, normal, criterion: str
) -> None:
    kd = np.full(4, 20.0)
    planner = impact_planner(spatial_arm, kd)
    assert planner.mechanism == "traced"  # r = 1, no closed form: traced
    plan = planner.plan(point, normal, criterion=criterion)
    p = np.asarray(point, dtype=float)
    u = -np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    limits = np.asarray(planner.lower_limits), np.asarray(planner.upper_limits)
    best = brute_force_best(spatial_arm, kd, p, u, limits, criterion)
    assert np.isfinite(best)
    assert plan.criterion_value >= best * (1 - GAP), (plan.criterion_value, best)
    assert plan.tip_error <= 1e-9
    assert np.all(plan.q >= limits[0] - 1e-12) and np.all(plan.q <= limits[1] + 1e-12)


def test_planner_choice_follows_the_self_motion_dimension(
    arm: ArmModel, spatial_arm: ArmModel
) -> None:
    """r = 1 with the planar 3R's closed form: closed form; r = 1 without: traced;
    r ≥ 2: searched."""
    assert impact_planner(arm, np.asarray(paper.KD)).mechanism == "closed_form"
    assert impact_planner(spatial_arm, np.full(4, 20.0)).mechanism == "traced"
    planar_4r = load_robot("planar_4r")
    kd_4r = np.asarray(planar_4r.description.kd)
    assert impact_planner(planar_4r.arm, kd_4r).mechanism == "searched"
    with pytest.raises(ValueError, match="r = 1"):
        impact_planner(planar_4r.arm, kd_4r, mechanism="traced")
    with pytest.raises(ValueError, match="closed-form"):  # a planar 4R has no 3R closed form
        impact_planner(planar_4r.arm, kd_4r, mechanism="closed_form")
    with pytest.raises(ValueError, match="closed-form"):  # nor a spatial 4R
        impact_planner(spatial_arm, np.full(4, 20.0), mechanism="closed_form")
    with pytest.raises(ValueError, match="mechanism must be one of"):
        impact_planner(arm, np.asarray(paper.KD), mechanism="grid")
