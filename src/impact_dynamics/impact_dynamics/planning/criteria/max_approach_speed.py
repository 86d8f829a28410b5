"""The fastest approach a force limit allows (ISO/TS 15066's power and force limiting), larger is
better: v = min(v_F, v_θ̇) [m/s] with, in the search, eq. 35's force speed
v_F = F_max v₀ / (K_e x_max(v₀)) (the peak force grows in proportion to the speed in eq. 35) and
the joint speed bound of the net-only approach v_θ̇ = min_i θ̇_max,i / |(J_H⁺ u)_i|; at the
answer the planner searches v_max on the sampled model of the controller as it runs
(:func:`...linear.safe_speed.max_approach_speed`)."""

from __future__ import annotations

import math

import numpy as np

from ...conditions import ImpactConditions
from ...measures.task_batch import TaskBatch
from .base import Criterion, GradientTerms
from .peak_penetration import PEAK_PENETRATION, peak_partials


class MaxApproachSpeed(Criterion):
    """v = min(v_F, v_θ̇) [m/s] (see the module); its gradient the bound's that is the smaller:
    ∂v_F = −v_F / x_max ∂x_max (through eq. 35's peak), ∂v_θ̇ = −v_θ̇ / w_i ∂w_i
    (w = J_H⁺ u, i the joint that binds: :meth:`.GradientTerms.add_joint_rate`).

    Args:
        force_limit: F_max [N] (NaN, the registry's: per newton of limit, v_F / F_max).
        joint_speed_limits: θ̇_max [rad/s] (None: no joint bound).
    """

    name = "max_approach_speed"
    sense = 1
    unit = "m/s"
    needs_force_limit = True
    #: the closed-form planar 3R's indices carry no approach rates: it ranks by the peak (the
    #: force), the joint bound checked at the answer
    ranked_by = "peak_penetration"

    def __init__(
        self, force_limit: float = math.nan, joint_speed_limits: tuple[float, ...] | None = None
    ) -> None:
        self.force_limit = force_limit
        self.joint_speed_limits = joint_speed_limits

    def bind(self, conditions: ImpactConditions) -> MaxApproachSpeed:
        return MaxApproachSpeed(conditions.force_limit, conditions.joint_speed_limits)

    def _bounds(
        self, task: TaskBatch, h1: float, wall_stiffness: float, v0: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """v_F, v_θ̇, the binding joint and the peak x_max (N each)."""
        force = 1.0 if math.isnan(self.force_limit) else self.force_limit
        peak = PEAK_PENETRATION.value(task, h1, wall_stiffness, v0)
        n = task.w.shape[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            v_force = force * v0 / (wall_stiffness * peak)
            if self.joint_speed_limits is None:
                return v_force, np.full(v_force.shape, np.inf), np.zeros(v_force.shape, int), peak
            limits = np.asarray(self.joint_speed_limits, dtype=float).reshape(n, 1)
            ratio = limits / np.abs(task.w)
        joint = np.argmin(ratio, axis=0)
        return v_force, ratio[joint, np.arange(joint.size)], joint, peak

    def value(self, task: TaskBatch, h1: float, wall_stiffness: float, v0: float) -> np.ndarray:
        v_force, v_joint, _, _ = self._bounds(task, h1, wall_stiffness, v0)
        return np.minimum(v_force, v_joint)

    def gradient(self, terms: GradientTerms, h1: float, wall_stiffness: float, v0: float) -> None:
        task = terms.task
        v_force, v_joint, joint, peak = self._bounds(task, h1, wall_stiffness, v0)
        by_force = v_force <= v_joint
        factor = np.where(by_force, -v_force / peak, 0.0)
        d_a, d_c = peak_partials(terms, h1, wall_stiffness, v0)
        terms.add_inverse_mass(factor * d_c * wall_stiffness)
        terms.add_damping(factor * d_a)
        w_i = task.w[joint, np.arange(joint.size)]
        with np.errstate(divide="ignore", invalid="ignore"):
            weight = np.where(by_force, 0.0, -v_joint / w_i)  # ∂(L/|w|) = −(L/|w|) ∂w / w
        terms.add_joint_rate(joint, np.nan_to_num(weight))


MAX_APPROACH_SPEED = MaxApproachSpeed()
