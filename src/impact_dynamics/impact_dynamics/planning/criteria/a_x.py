"""The paper's criterion: the effective damping a_x = h1 uᵀ J H⁻¹ K_D J_H⁺ u along the impact
direction [1/s] (eqs. 33–35), larger is better."""

from __future__ import annotations

import numpy as np

from ...measures.task_batch import TaskBatch
from .base import Criterion, GradientTerms


class EffectiveDamping(Criterion):
    """a_x [1/s] (eq. 35): ∂a_x = h1 ∂(a_x / h1) (:meth:`.GradientTerms.add_damping`)."""

    name = "a_x"
    sense = 1
    unit = "1/s"

    def value(self, task: TaskBatch, h1: float, wall_stiffness: float, v0: float) -> np.ndarray:
        return h1 * task.a_x

    def gradient(self, terms: GradientTerms, h1: float, wall_stiffness: float, v0: float) -> None:
        terms.add_damping(h1)


A_X = EffectiveDamping()
