"""The paper's k_x/m_x = uᵀ K_T u / uᵀ M u [1/s] (eq. 37), larger is better."""

from __future__ import annotations

import numpy as np

from ...measures.task_batch import TaskBatch
from .base import Criterion, GradientTerms


class StiffnessToMass(Criterion):
    """k_x/m_x [1/s] (eq. 37): ∂(uᵀ K_T u) = −2 (K_T u)ᵀ ∂J K_D⁻¹ Jᵀ K_T u and
    ∂(uᵀ M u) = −(2 (M u)ᵀ ∂J w − wᵀ ∂H w)."""

    name = "k_x_over_m_x"
    sense = 1
    unit = "1/s"

    def value(self, task: TaskBatch, h1: float, wall_stiffness: float, v0: float) -> np.ndarray:
        return task.kt_uu / task.m_locked

    def gradient(self, terms: GradientTerms, h1: float, wall_stiffness: float, v0: float) -> None:
        task = terms.task
        kt, ml, w, Mu = task.kt_uu, task.m_locked, task.w, task.Mu
        xt = task.K_T_u
        r = np.einsum("ain,an->in", task.J, xt) / task.kd[:, None]
        terms.e += [(-2.0 / ml) * xt, (2.0 * kt / ml**2) * Mu]
        terms.x += [r, w]
        terms.p += [(kt / ml**2) * w]
        terms.r += [w]


K_X_OVER_M_X = StiffnessToMass()
