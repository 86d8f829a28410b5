"""The impact indices of eqs. 15 and 33–37 for any task dimension m (2 or 3) and n joints.

Along the impact direction u (unit, u = −n for the wall's outward normal n), with M⁻¹ = J H⁻¹ Jᵀ
(eq. 8), J_H⁺ = H⁻¹ Jᵀ M (eq. 6), A = h1 J H⁻¹ K_D J_H⁺ (eq. 33) and K_T = (J K_D⁻¹ Jᵀ)⁻¹
(eq. 36):

- a_x = uᵀ A u [1/s], c_x = K_e uᵀ M⁻¹ u [1/s²] (eq. 35);
- the frictionless-wall mass 1/(uᵀ M⁻¹ u) and the locked-tangent mass uᵀ M u (eq. 15) [kg];
- k_x/m_x = (uᵀ K_T u)/(uᵀ M u) [1/s] (eq. 37);
- the 1-D model's peak penetration (eq. 35) for approach speed v₀.

:func:`impact_indices` evaluates one configuration with the single-configuration functions of
:mod:`.operational`, :mod:`.indices` and :mod:`.impact_1d` (the reference, and the n-joint
planner's answer); :func:`.indices.indices_batch` with ``closed_form=False`` evaluates N
configurations at once for its search. For the paper's planar arm both agree with the 2×2
closed forms of :func:`.indices.indices_batch`; the tests check that.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..law.operational import (
    SINGULAR_CONDITION,
    effective_mass_free,
    effective_mass_locked,
    operational_inertia,
    unit_direction,
)
from .impact_1d import ImpactPrediction, predict_impact
from .indices import (
    PAPER_CONDITIONS,
    ImpactConditions,
    TaskIndices,
    cartesian_damping,
    damping_map,
    damping_to_mass_ratio,
    effective_damping,
    effective_stiffness_ratio,
)


@dataclass(frozen=True)
class ImpactIndices(TaskIndices[float]):
    """The :class:`.indices.TaskIndices` of one configuration along u (eqs. 15, 35–37), with:

    Attributes:
        prediction: the 1-D model's peak, time to peak and separation (eq. 35).
        peak_force: K_e × the predicted peak penetration [N].
        J_H_pinv: the inertia-weighted pseudoinverse, n×m [rad/m] (for net-only approach rates).
        condition: cond(J H⁻¹ Jᵀ).
    """

    prediction: ImpactPrediction
    peak_force: float
    J_H_pinv: np.ndarray
    condition: float

    def value(self, criterion: str) -> float:
        """The value of a planner criterion (``a_x``, ``k_x_over_m_x``, ``effective_mass``,
        ``peak_penetration``)."""
        if criterion == "peak_penetration":
            return self.prediction.peak_penetration
        return float(getattr(self, criterion))


def impact_indices(
    J: np.ndarray,
    H_inv: np.ndarray,
    u: np.ndarray,
    kd: np.ndarray,
    conditions: ImpactConditions = PAPER_CONDITIONS,
    *,
    max_condition: float = SINGULAR_CONDITION,
) -> ImpactIndices:
    """Eqs. 15, 33–37 at one configuration (J: m×n [m/rad], H⁻¹: n×n, u: m, kd: n [N m s/rad]).

    Raises:
        SingularConfigurationError: cond(J H⁻¹ Jᵀ) above ``max_condition``.
        ValueError: non-finite input or a zero u.
    """
    u = unit_direction(u, J.shape[0])
    kd = np.asarray(kd, dtype=float)
    op = operational_inertia(J, H_inv, max_condition=max_condition)
    a_x = effective_damping(damping_map(J, H_inv, kd, op.J_H_pinv, conditions.h1), u)
    c_x = effective_stiffness_ratio(op.M_inv, conditions.wall_stiffness, u)
    prediction = predict_impact(max(a_x, 0.0), c_x, conditions.approach_speed)
    return ImpactIndices(
        a_x=a_x,
        c_x=c_x,
        effective_mass=effective_mass_free(op.M_inv, u),
        effective_mass_locked=effective_mass_locked(op.M, u),
        k_x_over_m_x=damping_to_mass_ratio(cartesian_damping(J, kd), op.M, u),
        prediction=prediction,
        peak_force=prediction.peak_force(conditions.wall_stiffness),
        J_H_pinv=op.J_H_pinv,
        condition=op.condition,
    )

