"""The planner's criteria (one module each, impact_dynamics.planning.criteria): every analytic
gradient against central differences of its own value, on a spatial and a planar arm."""

from __future__ import annotations

import numpy as np
import pytest

from impact_dynamics.conditions import ImpactConditions
from impact_dynamics.model.robots import load_robot
from impact_dynamics.model.serial_chain import SerialChain
from impact_dynamics.planning import plan_request
from impact_dynamics.planning.criteria import CRITERIA, DEFAULT_CRITERION
from impact_dynamics.planning.criterion_batch import signed_criterion_and_gradient

STEP = 1e-6  # [rad] central differences


def test_the_registry_names_each_criterion_once() -> None:
    assert plan_request.CRITERIA is CRITERIA and DEFAULT_CRITERION == "a_x"
    assert list(CRITERIA) == [
        "a_x",
        "k_x_over_m_x",
        "effective_mass",
        "peak_penetration",
        "max_approach_speed",
    ]
    assert all(c.name == name and c.sense in (1, -1) for name, c in CRITERIA.items())
    assert [name for name, c in CRITERIA.items() if c.sampled] == ["peak_penetration"]
    assert [name for name, c in CRITERIA.items() if c.needs_force_limit] == ["max_approach_speed"]


@pytest.mark.parametrize("criterion", list(CRITERIA))
@pytest.mark.parametrize("robot", ["panda", "planar_4r"])
def test_analytic_gradient_matches_central_differences(robot: str, criterion: str) -> None:
    loaded = load_robot(robot)
    arm, desc = loaded.arm, loaded.description
    chain = SerialChain.from_arm(arm)
    kd = np.asarray(desc.kd, dtype=float)
    u = -np.asarray(desc.wall_normal, dtype=float)
    # the speed criterion with a force limit and the arm's joint speed limits, both bounds in play
    conditions = ImpactConditions(
        h1=1.5, force_limit=280.0, joint_speed_limits=tuple(arm.velocity_limits * 0.1)
    )
    rng = np.random.default_rng(7)
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    q = rng.uniform(lower + 0.2, upper - 0.2, (6, arm.n))
    value, grad, _, _ = signed_criterion_and_gradient(chain, q, u, kd, criterion, conditions, 1e8)
    assert np.all(np.isfinite(value))
    for k in range(arm.n):
        step = np.zeros(arm.n)
        step[k] = STEP
        up = signed_criterion_and_gradient(chain, q + step, u, kd, criterion, conditions, 1e8)[0]
        down = signed_criterion_and_gradient(chain, q - step, u, kd, criterion, conditions, 1e8)[0]
        numeric = (up - down) / (2 * STEP)
        scale = np.maximum(np.abs(grad[:, k]), np.abs(value) * 1e-3)
        smooth = _away_from_the_kink(chain, q, u, kd, criterion, conditions)
        error = np.abs(grad[:, k] - numeric)[smooth]
        assert np.all(error <= 1e-4 * scale[smooth] + 1e-12), (criterion, k)


def _away_from_the_kink(chain, q, u, kd, criterion, conditions) -> np.ndarray:
    """Configurations where a criterion that is a minimum of two bounds is smooth (the speed's
    force and joint bounds 2 % apart, its binding joint clear of the next); all for the rest."""
    from impact_dynamics.measures.task_batch import TaskBatch

    chosen = CRITERIA[criterion].bind(conditions)
    if not chosen.needs_force_limit:
        return np.ones(q.shape[0], dtype=bool)
    state = chain.state_t(q.T)
    task = TaskBatch(state.H, state.J[list(chain.task_axes)], u, kd)
    args = (conditions.h1, conditions.wall_stiffness, conditions.approach_speed)
    v_force, v_joint, _, _ = chosen._bounds(task, *args)
    limits = np.asarray(conditions.joint_speed_limits)[:, None] / np.abs(task.w)
    second = np.sort(limits, axis=0)[1]
    return (np.abs(v_force / v_joint - 1) > 0.02) & (second / v_joint - 1 > 0.02)
