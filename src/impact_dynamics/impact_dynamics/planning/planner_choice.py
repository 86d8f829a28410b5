"""The one planner entry for every arm: the search of the self-motion chosen by its dimension.

For n joints and an m-D task the self-motion of a contact point has r = n − m dimensions
(:func:`self_motion_dimension`). :func:`impact_planner` picks how to search it from the maths,
not from the arm's name:

- r = 1 with a closed-form self-motion (a planar chain of three revolute joints, the paper's
  arm): traced exactly, both elbow branches, globally (:class:`.self_motion.SelfMotionPlanner`);
- otherwise (r ≥ 2, such as the planar 4R's 2 and the Panda's 4, or an r = 1 arm without a
  closed form): searched from many starts along the null space
  (:class:`.null_space.NullSpacePlanner`).

Both answer a :meth:`.planner_base.ContactPlanner.plan` request with an
:class:`.impact_plan.ImpactPlan` that carries the same indices, the 1-D and the sampled linear
predictions and the stability limit of the sampled loop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .null_space import DEFAULT_STARTS, NullSpacePlanner
from .plan_request import PLANNING_MAX_CONDITION
from .planner_base import ContactPlanner
from .self_motion import DEFAULT_SAMPLES, DEFAULT_TOLERANCE, SelfMotionPlanner

if TYPE_CHECKING:
    from ..model.arm import ArmModel


def self_motion_dimension(arm: ArmModel) -> int:
    """r = n − m: the dimension of the self-motion of a contact point (1 for the paper's arm)."""
    return arm.n - arm.m


def impact_planner(
    arm: ArmModel,
    kd: np.ndarray,
    *,
    nominal: np.ndarray | None = None,
    samples: int = DEFAULT_SAMPLES,
    tolerance: float = DEFAULT_TOLERANCE,
    starts: int = DEFAULT_STARTS,
    max_condition: float = PLANNING_MAX_CONDITION,
) -> ContactPlanner:
    """The impact planner of ``arm`` with damping diagonal ``kd`` [N m s/rad] (see the module).

    Args:
        nominal: an extra start of a searched self-motion (the arm's nominal configuration).
        samples, tolerance: grid samples per branch and tolerance on φ [rad] of a traced one.
        starts: random starts of a searched one.
        max_condition: configurations with cond(J H⁻¹ Jᵀ) above it count as singular.

    Raises:
        ValueError: the arm is not redundant, or bad settings.
    """
    kd = np.asarray(kd, dtype=float)
    if self_motion_dimension(arm) == 1:
        try:
            return SelfMotionPlanner.from_arm(
                arm, kd, samples=samples, tolerance=tolerance, max_condition=max_condition
            )
        except ValueError:  # no closed-form self-motion: search it
            if kd.shape != (arm.n,):
                raise
    return NullSpacePlanner.from_arm(
        arm, kd, nominal=nominal, starts=starts, max_condition=max_condition
    )
