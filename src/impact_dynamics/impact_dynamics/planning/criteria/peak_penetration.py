"""The least peak penetration [m], smaller is better: eq. 35's closed form in the search, the
sampled model of the controller as it runs (its gate, torque limits and gravity compensation)
for the ranking, the refinement and the reported value."""

from __future__ import annotations

import numpy as np

from ...measures.impact_1d import peak_penetration_batch
from ...measures.task_batch import TaskBatch
from .base import Criterion, GradientTerms

#: Relative step of the central differences of eq. 35's peak in a_x and c_x.
PEAK_STEP = 1e-6


class PeakPenetration(Criterion):
    """Eq. 35's peak x_max(a_x, c_x) [m] (c_x = K_e uᵀ M⁻¹ u): its partial derivatives by central
    differences, through a_x (:meth:`.GradientTerms.add_damping`) and uᵀ M⁻¹ u."""

    name = "peak_penetration"
    sense = -1
    unit = "m"
    screened_on = "a_x"
    sampled = True

    def value(self, task: TaskBatch, h1: float, wall_stiffness: float, v0: float) -> np.ndarray:
        return peak_penetration_batch(
            np.maximum(h1 * task.a_x, 0.0), wall_stiffness * task.minv_uu, v0
        )

    def gradient(self, terms: GradientTerms, h1: float, wall_stiffness: float, v0: float) -> None:
        d_a, d_c = peak_partials(terms, h1, wall_stiffness, v0)
        terms.add_inverse_mass(d_c * wall_stiffness)
        terms.add_damping(d_a)


def peak_partials(
    terms: GradientTerms, h1: float, wall_stiffness: float, v0: float
) -> tuple[np.ndarray, np.ndarray]:
    """h1 ∂x_max/∂a_x (0 where a_x ≤ 0) and ∂x_max/∂c_x of eq. 35's peak at the batch of
    ``terms``, by central differences: the weights of ∂(a_x/h1) and of ∂(uᵀ M⁻¹ u) / K_e."""
    task = terms.task
    a = np.maximum(h1 * task.a_x, 0.0)
    c = wall_stiffness * task.minv_uu
    da, dc = a * PEAK_STEP + 1e-300, c * PEAK_STEP
    peak = peak_penetration_batch
    d_a = (peak(a + da, c, v0) - peak(a - da, c, v0)) / (2 * da)
    d_c = (peak(a, c + dc, v0) - peak(a, c - dc, v0)) / (2 * dc)
    return np.where(h1 * task.a_x > 0.0, d_a * h1, 0.0), d_c


PEAK_PENETRATION = PeakPenetration()
