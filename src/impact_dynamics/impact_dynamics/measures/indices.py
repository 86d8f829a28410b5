"""Configuration indices of the impact planner (paper Section 4.3, eqs. 33–37).

Under net-only motion θ̇ = J_H⁺ ẋ (eq. 30) and the scaled damping torque, the tip obeys
ẍ + A ẋ + M⁻¹ K_e x = 0 (eqs. 33–34) with A = h1 J H⁻¹ K_D J_H⁺ (h1 = 1 in the paper; the null
torque adds no tip acceleration, so only h1 enters). Along the impact direction u this is the
scalar model ẍ + a_x ẋ + c_x x = 0 (eq. 35).

The functions below take one configuration's matrices (the reference); :class:`TaskIndices`
holds the five indices of one configuration or of many. :func:`indices_batch` computes them for
N configurations in one numpy pass, by the 2×2 closed forms (the paper arm's search) or for any
task dimension (the n-joint planner's); :func:`configuration_indices` is its answer for one
configuration, so a planner's search and its answer agree to the last bit. The tests compare
them all with the reference. :class:`ImpactConditions` is what they are judged for besides the
arm and K_D: h1, the wall's K_e and the approach speed v₀.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Generic, TypeVar

import numpy as np

from ..conditions import PAPER_CONDITIONS, ImpactConditions
from ..law.operational import (
    SINGULAR_CONDITION,
    OperationalInertia,
    operational_inertia,
    unit_direction,
)
from .batch_linalg import inverse_spd
from .impact_1d import peak_penetration_batch
from .task_batch import TaskBatch

#: cond(J H⁻¹ Jᵀ) from which :func:`indices_batch` (any m) gives NaN indices: the planners'
#: own limit (:data:`.plan_request.PLANNING_MAX_CONDITION`) is far below.
BATCH_SINGULAR_CONDITION = 1e15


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


V = TypeVar("V", float, np.ndarray)


@dataclass(frozen=True)
class TaskIndices(Generic[V]):
    """The five configuration indices along a unit impact direction u, of one configuration
    (floats) or of many (arrays); the fields every index record starts with.

    Attributes:
        a_x: uᵀ A u [1/s] (eq. 35).
        c_x: K_e uᵀ M⁻¹ u [1/s²] (eq. 35).
        effective_mass: 1/(uᵀ M⁻¹ u) [kg] (a frictionless wall).
        effective_mass_locked: uᵀ M u [kg] (eq. 15).
        k_x_over_m_x: (uᵀ K_T u)/(uᵀ M u) [1/s] (eq. 37).
    """

    a_x: V
    c_x: V
    effective_mass: V
    effective_mass_locked: V
    k_x_over_m_x: V

    def as_dict(self) -> dict[str, V]:
        """The five indices by name (JSON-friendly for one configuration)."""
        return {
            "a_x": self.a_x,
            "c_x": self.c_x,
            "effective_mass": self.effective_mass,
            "effective_mass_locked": self.effective_mass_locked,
            "k_x_over_m_x": self.k_x_over_m_x,
        }


@dataclass(frozen=True)
class ConfigurationIndices(TaskIndices[float]):
    """The :class:`TaskIndices` at one configuration, with its operational inertia.

    Attributes:
        operational: M⁻¹, M and J_H⁺ there (eqs. 6, 8).
    """

    operational: OperationalInertia


def configuration_indices(
    H: np.ndarray,
    J: np.ndarray,
    u: np.ndarray,
    kd: np.ndarray,
    conditions: ImpactConditions = PAPER_CONDITIONS,
    *,
    max_condition: float = SINGULAR_CONDITION,
) -> ConfigurationIndices:
    """Eqs. 15 and 33–37 at one configuration (H n×n [kg m²], J m×n [m/rad]) along unit u.

    The indices are :func:`indices_batch`'s for this one configuration (the 2×2 closed forms
    for a 2-D task, the general path otherwise), so a planner's answer and its search agree to
    the last bit; the tests check them against the single-matrix functions above.

    Args:
        kd: the diagonal of K_D [N m s/rad].
        conditions: h1 and K_e [N/m] (v₀ does not enter these indices).
        max_condition: cond(J H⁻¹ Jᵀ) above which the configuration counts as singular.

    Raises:
        SingularConfigurationError: the configuration is singular.
    """
    op = operational_inertia(J, np.linalg.inv(H), max_condition=max_condition)
    ind = indices_batch(
        H[None],
        J[None],
        u,
        kd,
        replace(conditions, approach_speed=0.0),
        closed_form=J.shape[0] == 2,
    )
    first = {name: float(values[0]) for name, values in ind.as_dict().items()}
    return ConfigurationIndices(**first, operational=op)


@dataclass(frozen=True)
class IndicesBatch(TaskIndices[np.ndarray]):
    """The :class:`TaskIndices` of N configurations (arrays of length N), with:

    Attributes:
        peak_penetration: peak of eq. 35 for approach speed v₀ [m].
        condition: cond(J H⁻¹ Jᵀ).
    """

    peak_penetration: np.ndarray
    condition: np.ndarray

    def criterion(self, name: str) -> np.ndarray:
        """The array of index ``name`` (a field name, e.g. a key of
        :data:`.plan_request.CRITERIA`)."""
        return getattr(self, name)

    def finite(self) -> np.ndarray:
        """Configurations whose a_x, c_x, k_x/m_x and peak penetration are all finite."""
        ok = np.ones(self.a_x.shape, dtype=bool)
        for values in (self.a_x, self.c_x, self.k_x_over_m_x, self.peak_penetration):
            ok &= np.isfinite(values)
        return ok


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


def _planar_task_matrices(
    H: np.ndarray, J: np.ndarray, u: np.ndarray, kd: np.ndarray, h1: float
) -> tuple[np.ndarray, ...]:
    """M⁻¹, M, K_T (N×2×2), a_x and cond(M⁻¹) (N) by the 2×2 closed forms; singular samples
    give inf/NaN entries and a large condition."""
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
        a_x = np.einsum("i,nij,j->n", u, A, u)
    return M_inv, M, K_T, a_x, _condition_sym2(M_inv)


def _general_task_matrices(
    H: np.ndarray, J: np.ndarray, u: np.ndarray, kd: np.ndarray, h1: float
) -> tuple[np.ndarray, ...]:
    """M⁻¹, M, K_T (N×m×m), a_x and cond(M⁻¹) (N) for any m, with a_x = h1 (H⁻¹Jᵀu)ᵀ K_D (J_H⁺u)
    (:class:`.task_batch.TaskBatch`, batched along the last axis). M and K_T of the samples
    that are not positive definite are NaN; the caller masks the samples with cond(M⁻¹) ≥
    :data:`BATCH_SINGULAR_CONDITION`. Call under ``np.errstate(all="ignore")``."""
    J_t = np.moveaxis(J, 0, -1)
    task = TaskBatch(np.moveaxis(H, 0, -1), J_t, u, kd)
    K_T = inverse_spd(np.einsum("ain,i,bin->abn", J_t, 1.0 / kd, J_t))
    return (
        np.moveaxis(task.M_inv, -1, 0),
        np.moveaxis(task.M, -1, 0),
        np.moveaxis(K_T, -1, 0),
        h1 * task.a_x,
        task.condition,
    )


def indices_batch(
    H: np.ndarray,
    J: np.ndarray,
    u: np.ndarray,
    kd: np.ndarray,
    conditions: ImpactConditions,
    closed_form: bool = True,
) -> IndicesBatch:
    """The batch form of eqs. 33–37 and 15 for H (N×n×n) and J (N×m×n) along unit u (m).

    Uses M⁻¹ = J H⁻¹ Jᵀ (eq. 8), J_H⁺ = H⁻¹ Jᵀ M (eq. 6), A = h1 J H⁻¹ K_D J_H⁺ (eq. 33),
    K_T = (J K_D⁻¹ Jᵀ)⁻¹ (eq. 36).

    Args:
        kd: diagonal of K_D [N m s/rad].
        conditions: h1, K_e [N/m] and v₀ [m/s].
        closed_form: the 2×2 closed forms (m = 2; the paper arm's search): singular samples
            give inf/NaN entries and a large condition. False: any m (the n-joint planner's):
            samples with cond(J H⁻¹ Jᵀ) ≥ :data:`BATCH_SINGULAR_CONDITION` get NaN indices, and
            no warning is raised for singular ones.

    Raises:
        ValueError: ``closed_form`` for a task that is not 2-D.
    """
    kd = np.asarray(kd, dtype=float)
    h1 = conditions.h1
    if closed_form:
        if J.shape[1] != 2:
            raise ValueError(f"the closed forms need a 2-D task, got J of shape {J.shape}")
        matrices = _planar_task_matrices(H, J, u, kd, h1)
        return _along_u(u, *matrices, conditions)
    with np.errstate(all="ignore"):
        matrices = _general_task_matrices(H, J, u, kd, h1)
        singular = ~(matrices[-1] < BATCH_SINGULAR_CONDITION)
        return _along_u(u, *matrices, conditions, singular)


def _along_u(
    u: np.ndarray,
    M_inv: np.ndarray,
    M: np.ndarray,
    K_T: np.ndarray,
    a_x: np.ndarray,
    condition: np.ndarray,
    conditions: ImpactConditions,
    singular: np.ndarray | None = None,
) -> IndicesBatch:
    """The indices of N configurations from their task matrices (see :func:`indices_batch`);
    NaN for the ``singular`` ones."""
    with np.errstate(divide="ignore", invalid="ignore"):
        minv_uu = np.einsum("i,nij,j->n", u, M_inv, u)
        m_locked = np.einsum("i,nij,j->n", u, M, u)
        c_x = conditions.wall_stiffness * minv_uu
        values = {
            "a_x": a_x,
            "c_x": c_x,
            "effective_mass": 1.0 / minv_uu,
            "effective_mass_locked": m_locked,
            "k_x_over_m_x": np.einsum("i,nij,j->n", u, K_T, u) / m_locked,
            "peak_penetration": peak_penetration_batch(
                np.maximum(a_x, 0.0), c_x, conditions.approach_speed
            ),
        }
    if singular is not None:
        values = {name: np.where(singular, np.nan, v) for name, v in values.items()}
    return IndicesBatch(**values, condition=condition)
