"""Configuration indices of the impact planner (paper Section 4.3, eqs. 33–37).

Under net-only motion θ̇ = J_H⁺ ẋ (eq. 30) and the scaled damping torque, the tip obeys
ẍ + A ẋ + M⁻¹ K_e x = 0 (eqs. 33–34) with A = h1 J H⁻¹ K_D J_H⁺ (h1 = 1 in the paper; the null
torque adds no tip acceleration, so only h1 enters). Along the impact direction u this is the
scalar model ẍ + a_x ẋ + c_x x = 0 (eq. 35).
"""

from __future__ import annotations

import numpy as np

from .operational import unit_direction


def _kd_matrix(kd: np.ndarray) -> np.ndarray:
    kd = np.asarray(kd, dtype=float)
    return kd if kd.ndim == 2 else np.diag(kd)


def damping_map(
    J: np.ndarray, H_inv: np.ndarray, kd: np.ndarray, J_H_pinv: np.ndarray, h1: float = 1.0
) -> np.ndarray:
    """A = h1 J H⁻¹ K_D J_H⁺, m×m [1/s] (eqs. 33–34)."""
    return h1 * (J @ H_inv @ _kd_matrix(kd) @ J_H_pinv)


def task_space_damping(kd: np.ndarray, J_H_pinv: np.ndarray) -> np.ndarray:
    """D = J_H⁺ᵀ K_D J_H⁺, m×m [N s/m]: symmetric positive semi-definite, and D = M A (h1 = 1)."""
    return J_H_pinv.T @ _kd_matrix(kd) @ J_H_pinv


def effective_damping(A: np.ndarray, u: np.ndarray) -> float:
    """a_x = uᵀ A u [1/s] (eq. 35)."""
    u = unit_direction(u, A.shape[0])
    return float(u @ A @ u)


def effective_stiffness_ratio(M_inv: np.ndarray, wall_stiffness: float, u: np.ndarray) -> float:
    """c_x = uᵀ M⁻¹ K_e u = K_e uᵀ M⁻¹ u [1/s²] (eq. 35), isotropic wall stiffness K_e [N/m]."""
    u = unit_direction(u, M_inv.shape[0])
    return float(wall_stiffness) * float(u @ M_inv @ u)


def cartesian_damping(J: np.ndarray, kd: np.ndarray) -> np.ndarray:
    """K_T = (J K_D⁻¹ Jᵀ)⁻¹, m×m [N s/m] (eq. 36)."""
    kd_inv = np.linalg.inv(_kd_matrix(kd))
    return np.linalg.inv(J @ kd_inv @ J.T)


def damping_to_mass_ratio(K_T: np.ndarray, M: np.ndarray, u: np.ndarray) -> float:
    """d_x = k_x / m_x = (uᵀ K_T u) / (uᵀ M u) [1/s] (eq. 37)."""
    u = unit_direction(u, M.shape[0])
    return float(u @ K_T @ u) / float(u @ M @ u)
