"""The mass the frictionless wall feels, 1/(uᵀ M⁻¹ u) [kg] (Khatib's effective mass), smaller
is better."""

from __future__ import annotations

import numpy as np

from ...measures.task_batch import TaskBatch
from .base import Criterion, GradientTerms


class EffectiveMass(Criterion):
    """1/(uᵀ M⁻¹ u) [kg]: ∂ = −∂(uᵀ M⁻¹ u) / (uᵀ M⁻¹ u)²."""

    name = "effective_mass"
    sense = -1
    unit = "kg"

    def value(self, task: TaskBatch, h1: float, wall_stiffness: float, v0: float) -> np.ndarray:
        return 1.0 / task.minv_uu

    def gradient(self, terms: GradientTerms, h1: float, wall_stiffness: float, v0: float) -> None:
        terms.add_inverse_mass(-1.0 / terms.task.minv_uu**2)


EFFECTIVE_MASS = EffectiveMass()
