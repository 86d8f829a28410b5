"""The one planner entry for every arm: the search of the self-motion chosen by its dimension.

For n joints and an m-D task the self-motion of a contact point has r = n − m dimensions
(:func:`self_motion_dimension`). :func:`impact_planner` picks how to search it from the maths,
not from the arm's name:

- r = 1 with a closed-form self-motion (a planar chain of three revolute joints, the paper's
  arm): traced exactly, both elbow branches, globally (:class:`.self_motion.SelfMotionPlanner`);
- r = 1 without one (any other chain of n = m + 1 revolute joints, such as a spatial 4R with a
  3-D task): its curves traced by continuation, every one the starts reach, both ways
  (:class:`.traced_self_motion.TracedSelfMotionPlanner`);
- r ≥ 2 (the planar 4R's 2, the Panda's 4): searched from many starts along the null space
  (:class:`.null_space.NullSpacePlanner`).

Both answer a :meth:`.planner_base.ContactPlanner.plan` request with an
:class:`.impact_plan.ImpactPlan` that carries the same indices, the 1-D and the sampled linear
predictions and the stability limit of the sampled loop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .null_space import NullSpacePlanner
from .plan_request import PLANNING_MAX_CONDITION
from .planner_base import ContactPlanner
from .self_motion import DEFAULT_SAMPLES, DEFAULT_TOLERANCE, SelfMotionPlanner
from .traced_self_motion import TracedSelfMotionPlanner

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
    starts: int | None = None,
    max_condition: float = PLANNING_MAX_CONDITION,
) -> ContactPlanner:
    """The impact planner of ``arm`` with damping diagonal ``kd`` [N m s/rad] (see the module).

    Args:
        nominal: an extra start of a searched self-motion (the arm's nominal configuration).
        samples, tolerance: grid samples per branch and tolerance on φ [rad] of a closed-form
            self-motion (the tolerance is also the one on the curve parameter [rad] of a
            traced one).
        starts: starts of a traced or searched one (None: that planner's default).
        max_condition: configurations with cond(J H⁻¹ Jᵀ) above it count as singular.

    Raises:
        ValueError: the arm is not redundant, or bad settings.
    """
    kd = np.asarray(kd, dtype=float)
    searched = {"nominal": nominal, "max_condition": max_condition}
    if starts is not None:
        searched["starts"] = starts
    if self_motion_dimension(arm) == 1:
        try:
            return SelfMotionPlanner.from_arm(
                arm, kd, samples=samples, tolerance=tolerance, max_condition=max_condition
            )
        except ValueError:  # no closed-form self-motion: trace its curves
            if kd.shape != (arm.n,):
                raise
        return TracedSelfMotionPlanner.from_arm(arm, kd, tolerance=tolerance, **searched)
    return NullSpacePlanner.from_arm(arm, kd, **searched)
