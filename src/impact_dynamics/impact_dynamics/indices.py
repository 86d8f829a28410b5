"""Configuration indices of the impact planner (paper Section 4.3, eqs. 33–37).

Under net-only motion θ̇ = J_H⁺ ẋ (eq. 30) and the scaled damping torque, the tip obeys
ẍ + A ẋ + M⁻¹ K_e x = 0 (eqs. 33–34) with A = h1 J H⁻¹ K_D J_H⁺ (h1 = 1 in the paper; the null
torque adds no tip acceleration, so only h1 enters). Along the impact direction u this is the
scalar model ẍ + a_x ẋ + c_x x = 0 (eq. 35).

The functions below take one configuration's matrices; :func:`indices_batch` computes the same
indices for N configurations in one numpy pass (the planner's search; a test compares the two).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .impact_1d import peak_penetration_batch
from .operational import (
    SINGULAR_CONDITION,
    OperationalInertia,
    operational_inertia,
    unit_direction,
)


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


@dataclass(frozen=True)
class ConfigurationIndices:
    """The configuration indices at one configuration along a unit impact direction u.

    Attributes:
        a_x: uᵀ A u [1/s] (eq. 35).
        c_x: K_e uᵀ M⁻¹ u [1/s²] (eq. 35).
        effective_mass: 1/(uᵀ M⁻¹ u) [kg] (a frictionless wall).
        effective_mass_locked: uᵀ M u [kg] (eq. 15).
        k_x_over_m_x: (uᵀ K_T u)/(uᵀ M u) [1/s] (eq. 37).
        operational: M⁻¹, M and J_H⁺ there (eqs. 6, 8).
    """

    a_x: float
    c_x: float
    effective_mass: float
    effective_mass_locked: float
    k_x_over_m_x: float
    operational: OperationalInertia

    def as_dict(self) -> dict[str, float]:
        """The five indices by name (JSON-friendly)."""
        return {
            "a_x": self.a_x,
            "c_x": self.c_x,
            "effective_mass": self.effective_mass,
            "effective_mass_locked": self.effective_mass_locked,
            "k_x_over_m_x": self.k_x_over_m_x,
        }


def configuration_indices(
    H: np.ndarray,
    J: np.ndarray,
    u: np.ndarray,
    kd: np.ndarray,
    *,
    h1: float,
    wall_stiffness: float,
    max_condition: float = SINGULAR_CONDITION,
) -> ConfigurationIndices:
    """Eqs. 15 and 33–37 at one configuration (H n×n [kg m²], J 2×n [m/rad]) along unit u.

    The indices are :func:`indices_batch`'s for this one configuration, so the planner's answer
    and its search agree to the last bit; the tests check them against the single-matrix
    functions above.

    Args:
        kd: the diagonal of K_D [N m s/rad].
        h1: net damping scale (eq. 18); wall_stiffness: K_e [N/m].
        max_condition: cond(J H⁻¹ Jᵀ) above which the configuration counts as singular.

    Raises:
        SingularConfigurationError: the configuration is singular.
    """
    op = operational_inertia(J, np.linalg.inv(H), max_condition=max_condition)
    ind = indices_batch(
        H[None], J[None], u, kd, h1=h1, wall_stiffness=wall_stiffness, approach_speed=0.0
    )
    return ConfigurationIndices(
        a_x=float(ind.a_x[0]),
        c_x=float(ind.c_x[0]),
        effective_mass=float(ind.effective_mass[0]),
        effective_mass_locked=float(ind.effective_mass_locked[0]),
        k_x_over_m_x=float(ind.k_x_over_m_x[0]),
        operational=op,
    )


@dataclass(frozen=True)
class IndicesBatch:
    """Configuration indices of N configurations (arrays of length N).

    Attributes:
        a_x: uᵀ A u [1/s] (eq. 35).
        c_x: K_e uᵀ M⁻¹ u [1/s²] (eq. 35).
        effective_mass: 1/(uᵀ M⁻¹ u) [kg].
        effective_mass_locked: uᵀ M u [kg] (eq. 15).
        k_x_over_m_x: (uᵀ K_T u)/(uᵀ M u) [1/s] (eq. 37).
        peak_penetration: peak of eq. 35 for approach speed v₀ [m].
        condition: cond(J H⁻¹ Jᵀ).
    """

    a_x: np.ndarray
    c_x: np.ndarray
    effective_mass: np.ndarray
    effective_mass_locked: np.ndarray
    k_x_over_m_x: np.ndarray
    peak_penetration: np.ndarray
    condition: np.ndarray

    def criterion(self, name: str) -> np.ndarray:
        """The array of index ``name`` (a field name, e.g. a key of
        :data:`.self_motion.CRITERIA`)."""
        return getattr(self, name)


def _inv2(m: np.ndarray) -> np.ndarray:
    """Inverse of a batch of 2×2 matrices (N×2×2), closed form."""
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    out = np.empty_like(m)
    out[:, 0, 0] = m[:, 1, 1]
    out[:, 1, 1] = m[:, 0, 0]
    out[:, 0, 1] = -m[:, 0, 1]
    out[:, 1, 0] = -m[:, 1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return out / det[:, None, None]


def _condition_sym2(m: np.ndarray) -> np.ndarray:
    """2-norm condition number of a batch of symmetric positive semi-definite 2×2 matrices."""
    mean = 0.5 * (m[:, 0, 0] + m[:, 1, 1])
    radius = np.hypot(0.5 * (m[:, 0, 0] - m[:, 1, 1]), m[:, 0, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = (mean + radius) / (mean - radius)
    return np.where(mean - radius > 0.0, cond, np.inf)


def indices_batch(
    H: np.ndarray,
    J: np.ndarray,
    u: np.ndarray,
    kd: np.ndarray,
    *,
    h1: float,
    wall_stiffness: float,
    approach_speed: float,
) -> IndicesBatch:
    """The batch form of eqs. 33–37 and 15 for H (N×n×n) and J (N×2×n) along unit u.

    Uses M⁻¹ = J H⁻¹ Jᵀ (eq. 8), J_H⁺ = H⁻¹ Jᵀ M (eq. 6), A = h1 J H⁻¹ K_D J_H⁺ (eq. 33),
    K_T = (J K_D⁻¹ Jᵀ)⁻¹ (eq. 36). Singular samples give inf/NaN entries and a large condition.

    Args:
        kd: diagonal of K_D [N m s/rad].
        h1: net damping scale; wall_stiffness: K_e [N/m]; approach_speed: v₀ [m/s].
    """
    kd = np.asarray(kd, dtype=float)
    H_inv = np.linalg.inv(H)
    HiJt = H_inv @ np.swapaxes(J, 1, 2)  # N×n×2
    M_inv = J @ HiJt
    M_inv = 0.5 * (M_inv + np.swapaxes(M_inv, 1, 2))
    M = _inv2(M_inv)
    J_H_pinv = HiJt @ M
    A = h1 * (J @ (H_inv * kd[None, None, :]) @ J_H_pinv)
    JKJ = (J / kd[None, None, :]) @ np.swapaxes(J, 1, 2)
    K_T = _inv2(JKJ)
    with np.errstate(divide="ignore", invalid="ignore"):
        minv_uu = np.einsum("i,nij,j->n", u, M_inv, u)
        m_locked = np.einsum("i,nij,j->n", u, M, u)
        a_x = np.einsum("i,nij,j->n", u, A, u)
        c_x = wall_stiffness * minv_uu
        k_over_m = np.einsum("i,nij,j->n", u, K_T, u) / m_locked
        penetration = peak_penetration_batch(np.maximum(a_x, 0.0), c_x, approach_speed)
        m_free = 1.0 / minv_uu
    return IndicesBatch(
        a_x=a_x,
        c_x=c_x,
        effective_mass=m_free,
        effective_mass_locked=m_locked,
        k_x_over_m_x=k_over_m,
        peak_penetration=penetration,
        condition=_condition_sym2(M_inv),
    )
