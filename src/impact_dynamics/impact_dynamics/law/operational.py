"""Operational-space inertia and the inertia-weighted pseudoinverse (paper Section 2.1).

With H the n×n joint inertia and J the m×n tip Jacobian:

- M⁻¹ = J H⁻¹ Jᵀ (eq. 8) is the inverse task-space mass [1/kg];
- M = (J H⁻¹ Jᵀ)⁻¹ is the task-space mass [kg];
- J_H⁺ = H⁻¹ Jᵀ M (eq. 6) is the inertia-weighted, dynamically consistent g-inverse [rad/m]:
  J J_H⁺ = I, and null torques (I − Jᵀ J_H⁺ᵀ) τ give no tip acceleration.

Eq. 9 (H = Jᵀ M J) holds only for a square J and is not used for the redundant arm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Condition number of J H⁻¹ Jᵀ above which the configuration is treated as singular.
SINGULAR_CONDITION = 1e8


class SingularConfigurationError(ValueError):
    """J H⁻¹ Jᵀ is (numerically) singular: the tip cannot move in some task direction."""


@dataclass(frozen=True)
class OperationalInertia:
    """Task-space inertia at one configuration.

    Attributes:
        M_inv: J H⁻¹ Jᵀ, m×m [1/kg] (eq. 8).
        M: its (possibly damped) inverse, m×m [kg].
        J_H_pinv: H⁻¹ Jᵀ M, n×m [rad/m] (eq. 6).
        condition: condition number of M_inv.
        damped: True when M was computed with damping because M_inv was ill-conditioned.
    """

    M_inv: np.ndarray
    M: np.ndarray
    J_H_pinv: np.ndarray
    condition: float
    damped: bool


def inverse_task_mass(J: np.ndarray, H_inv: np.ndarray) -> np.ndarray:
    """M⁻¹ = J H⁻¹ Jᵀ [1/kg] (eq. 8)."""
    return J @ H_inv @ J.T


def damping_lambda2(largest_eigenvalue: float, max_condition: float) -> float:
    """λ² [1/kg] of the damped inverse (M⁻¹ + λ² I)⁻¹ of an ill-conditioned M⁻¹.

    The one damping rule of the suite: λ² = λ_max(M⁻¹) / max_condition, so the damped matrix's
    condition stays near ``max_condition`` whatever the arm's scale; 1/max_condition when M⁻¹
    vanishes altogether.
    """
    lam2 = max(float(largest_eigenvalue), 0.0) / max_condition
    return lam2 if lam2 > 0.0 else 1.0 / max_condition


def operational_inertia(
    J: np.ndarray,
    H_inv: np.ndarray,
    *,
    allow_damping: bool = False,
    max_condition: float = SINGULAR_CONDITION,
) -> OperationalInertia:
    """Task-space mass M and J_H⁺ (eqs. 6, 8).

    Args:
        J: m×n tip Jacobian [m/rad].
        H_inv: n×n inverse joint inertia [1/(kg m²)].
        allow_damping: invert an ill-conditioned M⁻¹ (condition above ``max_condition``) as
            (M⁻¹ + λ² I)⁻¹ with λ² of :func:`damping_lambda2` instead of raising.
        max_condition: threshold on cond(M⁻¹).

    Raises:
        SingularConfigurationError: M⁻¹ ill-conditioned and no damping allowed.
        ValueError: non-finite inputs.
    """
    if not (np.all(np.isfinite(J)) and np.all(np.isfinite(H_inv))):
        raise ValueError("J and H^-1 must be finite")
    M_inv = inverse_task_mass(J, H_inv)
    condition = float(np.linalg.cond(M_inv))
    damped = not np.isfinite(condition) or condition > max_condition
    if damped:
        if not allow_damping:
            raise SingularConfigurationError(
                f"singular configuration: cond(J H^-1 J^T) = {condition:.3g} > {max_condition:.3g}"
            )
        lam2 = damping_lambda2(float(np.linalg.eigvalsh(M_inv)[-1]), max_condition)
        M = np.linalg.inv(M_inv + lam2 * np.eye(M_inv.shape[0]))
    else:
        M = np.linalg.inv(M_inv)
    M = 0.5 * (M + M.T)
    return OperationalInertia(
        M_inv=M_inv, M=M, J_H_pinv=H_inv @ J.T @ M, condition=condition, damped=damped
    )


def unit_direction(u: np.ndarray, dim: int) -> np.ndarray:
    """Return u / |u| as a float array of length ``dim``.

    Raises:
        ValueError: wrong length, non-finite or zero vector.
    """
    u = np.asarray(u, dtype=float)
    if u.shape != (dim,):
        raise ValueError(f"direction must have {dim} components, got shape {u.shape}")
    norm = float(np.linalg.norm(u))
    if not np.isfinite(norm) or norm < 1e-12:
        raise ValueError(f"direction must be finite and non-zero, got {u.tolist()}")
    return u / norm


def effective_mass_locked(M: np.ndarray, u: np.ndarray) -> float:
    """The paper's m_u = uᵀ M u [kg] (eq. 15).

    This is the mass felt along u when the tip's motion across u is locked (e.g. by friction or a
    constraint). It governs the impulse of eq. 10 in the paper's derivation.
    """
    u = unit_direction(u, M.shape[0])
    return float(u @ M @ u)


def effective_mass_free(M_inv: np.ndarray, u: np.ndarray) -> float:
    """1/(uᵀ M⁻¹ u) [kg]: the mass a frictionless wall with normal ±u feels (Khatib).

    The tip may slide along the wall, so only the component of M⁻¹ along u couples to the wall
    force; the undamped impact of the simulator has peak penetration v₀ √(m/K_e) with this m.
    Always ≤ uᵀ M u (Cauchy–Schwarz in the M-metric).
    """
    u = unit_direction(u, M_inv.shape[0])
    return 1.0 / float(u @ M_inv @ u)
