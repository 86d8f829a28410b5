"""The n-joint planner's default search against a 10× longer one and an independent optimizer
(issue 23), for the Panda and the planar 4R.

- The 10× longer search is the same planner with 10× the starts, the refined rows and the
  Newton-polished rows, 3× the iterations and another seed (:func:`ten_times_longer`); the
  default's criterion must be within 0.1 % of it.
- The independent check is a many-start SLSQP (scipy) on Pinocchio's own quantities
  (``ArmModel.kinematics``, :func:`impact_indices`), nothing of the planner's numerics; the
  default's a_x must be within 0.1 % of the best it finds (or better).

Timing is the benchmark's business (``bench/bench_arms.py``), not a pass/fail test here.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from impact_dynamics import ArmModel, ImpactConditions
from impact_dynamics.law.operational import SingularConfigurationError
from impact_dynamics.measures.task_indices import impact_indices
from impact_dynamics.model.robots import load_robot
from impact_dynamics.planning.plan_request import CRITERIA
from impact_dynamics.planning.planner import ImpactPlanner
from impact_dynamics.planning.planner_choice import impact_planner

#: Relative gap allowed between the default search and the reference.
GAP = 1e-3


def planner(name: str, **settings: int) -> ImpactPlanner:
    loaded = load_robot(name)
    d = loaded.description
    kd, nominal = np.asarray(d.kd), np.asarray(d.nominal_q)
    planned = impact_planner(loaded.arm, kd, nominal=nominal, **settings)
    assert planned.mechanism == "searched"
    return planned


def ten_times_longer(name: str) -> ImpactPlanner:
    """10× the starts, refined and polished rows, 3× the iterations, another seed."""
    default = planner(name)
    return planner(
        name,
        starts=10 * default.starts,
        refine=10 * default.refine,
        polish=10 * default.polish,
        iterations=3 * default.iterations,
        seed=7,
    )


@pytest.fixture(scope="module")
def planners() -> dict:
    return {
        name: (planner(name), ten_times_longer(name)) for name in ("panda", "planar_4r")
    }


def assert_within(value: float, reference: float, criterion: str) -> None:
    """value no worse than reference by more than GAP (relative), in the criterion's sense."""
    sign = CRITERIA[criterion].sense
    assert sign * value >= sign * reference - GAP * abs(reference), (value, reference)


#: A wall tilted towards +y over the table.
RIDGE_NORMAL = tuple(np.array((0.0, 0.4, 1.0)) / np.hypot(0.4, 1.0))

CASES = [
    ("panda", (0.5, 0.0, 0.2), (0.0, 0.0, 1.0), "a_x"),
    ("panda", (0.5, 0.0, 0.2), (0.0, 0.0, 1.0), "peak_penetration"),
    ("panda", (0.35, -0.2, 0.2), (0.0, 0.0, 1.0), "a_x"),
    ("panda", (0.5, 0.0, 0.2), (-0.5, 0.0, 1.0), "peak_penetration"),
    ("planar_4r", (1.6, 0.0), (-1.0, 0.0), "a_x"),
    # the optimum on a narrow ridge near a singular configuration (σ_min(J) ≈ 5 mm/rad): the
    # polished rows need more Newton steps than the first ones to climb along it, and the peak's
    # basin there is narrower than a_x's (found by climbing a_x first)
    ("panda", (0.5, 0.1, 0.2), RIDGE_NORMAL, "a_x"),
    ("panda", (0.5, 0.1, 0.2), RIDGE_NORMAL, "peak_penetration"),
]


@pytest.mark.parametrize(("name", "point", "normal", "criterion"), CASES)
def test_default_search_within_a_tenth_percent_of_a_ten_times_longer_one(
    planners: dict, name: str, point, normal, criterion: str
) -> None:
    default, longer = planners[name]
    plan = default.plan(point, normal, criterion=criterion)
    reference = longer.plan(point, normal, criterion=criterion)
    assert_within(plan.criterion_value, reference.criterion_value, criterion)
    assert plan.tip_error <= 1e-9
    assert np.all(plan.q >= np.asarray(default.lower_limits) - 1e-12)
    assert np.all(plan.q <= np.asarray(default.upper_limits) + 1e-12)


def slsqp_best_a_x(
    arm: ArmModel,
    kd: np.ndarray,
    point: np.ndarray,
    u: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
    starts: np.ndarray,
) -> float:
    """The best a_x of SLSQP runs from the rows of ``starts`` [rad], with the constraint
    tip(θ) = p and the joint limits, on Pinocchio's H⁻¹ and J (scipy's difference gradient)."""
    lower, upper = limits
    conditions = ImpactConditions()

    def negative_a_x(q: np.ndarray) -> float:
        kin = arm.kinematics(q)
        try:
            return -impact_indices(kin.J, kin.H_inv, u, kd, conditions, max_condition=1e4).a_x
        except SingularConfigurationError:
            return 0.0

    best = -np.inf
    for q0 in starts:
        result = minimize(
            negative_a_x,
            q0,
            method="SLSQP",
            bounds=list(zip(lower, upper, strict=True)),
            constraints=[
                {
                    "type": "eq",
                    "fun": lambda q: arm.tip_position(q) - point,
                    "jac": lambda q: arm.jacobian(q),
                }
            ],
            options={"maxiter": 80, "ftol": 1e-12},
        )
        q = np.clip(result.x, lower, upper)
        if np.linalg.norm(arm.tip_position(q) - point) <= 1e-9:
            best = max(best, -negative_a_x(q))
    return best


@pytest.mark.parametrize(
    ("name", "point", "normal", "starts"),
    [("panda", (0.5, 0.0, 0.2), (0.0, 0.0, 1.0), 4), ("planar_4r", (1.6, 0.0), (-1.0, 0.0), 8)],
)
def test_default_search_matches_an_independent_many_start_slsqp(
    planners: dict, name: str, point, normal, starts: int
) -> None:
    """Not worse than the best of seeded uniform random SLSQP starts, and a local optimum by
    SLSQP's own numerics (started at the answer, it gains less than 0.1 %)."""
    default, _ = planners[name]
    loaded = load_robot(name)
    plan = default.plan(point, normal)
    p = np.asarray(point, dtype=float)
    u = -np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    limits = np.asarray(default.lower_limits), np.asarray(default.upper_limits)
    kd = np.asarray(loaded.description.kd)
    random = np.random.default_rng(3).uniform(*limits, (starts, limits[0].size))
    best = slsqp_best_a_x(loaded.arm, kd, p, u, limits, random)
    assert np.isfinite(best)
    assert plan.a_x >= best * (1 - GAP), (plan.a_x, best)
    polished = slsqp_best_a_x(loaded.arm, kd, p, u, limits, plan.q[None])
    assert plan.a_x >= polished * (1 - GAP), (plan.a_x, polished)
