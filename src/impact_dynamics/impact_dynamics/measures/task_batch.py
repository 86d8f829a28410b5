"""The task-space quantities of eqs. 6–8 and 33–37 for N configurations, batched along the last
axis, each computed only when asked for.

:func:`.indices.indices_batch` (any task dimension m) and the n-joint planner's criterion
(:func:`.chain_search.score`) evaluate thousands of configurations per call; at
the planner's batch sizes numpy's per-call overhead, not the arithmetic, sets the cost, so the
steps here are few and each runs over the whole batch (:mod:`.batch_linalg`):

- H = L Lᵀ (Cholesky) and W = L⁻¹, so Y = W Jᵀ, M⁻¹ = J H⁻¹ Jᵀ = Yᵀ Y (eq. 8), H⁻¹ Jᵀ = Wᵀ Y
  and H⁻¹ = Wᵀ W are products;
- M = (M⁻¹)⁻¹ and cond(M⁻¹) = λ_max(M⁻¹) λ_max(M);
- a_x = h1 (H⁻¹ Jᵀ u)ᵀ K_D (J_H⁺ u) (eqs. 6, 33–35);
- uᵀ K_T u with K_T = (J K_D⁻¹ Jᵀ)⁻¹ (eq. 36) by one m×m Cholesky solve.

Shapes: H n×n×N [kg m²], J m×n×N [m/rad], u (m) unit, kd (n) [N m s/rad]. Configurations that
are not positive definite give NaN or inf (no warning); the callers mask them by the condition.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .batch_linalg import cholesky, condition_spd, inverse_spd, solve_lower, solve_spd


@dataclass(frozen=True)
class TaskBatch:
    """Lazily computed task quantities of N configurations (the batch last).

    Attributes:
        H: joint inertia, n×n×N [kg m²]; J: tip position Jacobian, m×n×N [m/rad].
        u: unit impact direction (m); kd: diagonal of K_D (n) [N m s/rad].
    """

    H: np.ndarray
    J: np.ndarray
    u: np.ndarray
    kd: np.ndarray

    @cached_property
    def W(self) -> np.ndarray:
        """L⁻¹ (n×n×N, lower triangular) for H = L Lᵀ (Cholesky)."""
        n = self.H.shape[0]
        return solve_lower(cholesky(self.H), np.eye(n)[:, :, None])

    @cached_property
    def Y(self) -> np.ndarray:
        """L⁻¹ Jᵀ, n×m×N."""
        return np.einsum("ijn,ajn->ian", self.W, self.J)

    @cached_property
    def B(self) -> np.ndarray:
        """H⁻¹ Jᵀ = L⁻ᵀ L⁻¹ Jᵀ, n×m×N [rad/(kg m)]."""
        return np.einsum("kin,kan->ian", self.W, self.Y)

    @cached_property
    def H_inv(self) -> np.ndarray:
        """H⁻¹ = L⁻ᵀ L⁻¹, n×n×N [1/(kg m²)]."""
        return np.einsum("kin,kjn->ijn", self.W, self.W)

    @cached_property
    def M_inv(self) -> np.ndarray:
        """M⁻¹ = J H⁻¹ Jᵀ = Yᵀ Y, m×m×N [1/kg] (eq. 8)."""
        Y = self.Y
        return np.einsum("ian,ibn->abn", Y, Y)

    @cached_property
    def M(self) -> np.ndarray:
        """M = (J H⁻¹ Jᵀ)⁻¹, m×m×N [kg] (NaN where M⁻¹ is not positive definite)."""
        return inverse_spd(self.M_inv)

    @cached_property
    def condition(self) -> np.ndarray:
        """cond(M⁻¹) (N): inf where M⁻¹ is not positive definite."""
        return condition_spd(self.M_inv, self.M)

    @cached_property
    def minv_uu(self) -> np.ndarray:
        """uᵀ M⁻¹ u (N) [1/kg]."""
        return np.einsum("a,abn,b->n", self.u, self.M_inv, self.u)

    @cached_property
    def m_locked(self) -> np.ndarray:
        """uᵀ M u (N) [kg] (eq. 15)."""
        return np.einsum("a,abn,b->n", self.u, self.M, self.u)

    @cached_property
    def Mu(self) -> np.ndarray:
        """M u, m×N [kg]."""
        return np.einsum("abn,b->an", self.M, self.u)

    @cached_property
    def b(self) -> np.ndarray:
        """H⁻¹ Jᵀ u, n×N."""
        return np.einsum("ian,a->in", self.B, self.u)

    @cached_property
    def w(self) -> np.ndarray:
        """J_H⁺ u = H⁻¹ Jᵀ M u, n×N [rad/m] (eq. 6)."""
        return np.einsum("ian,an->in", self.B, self.Mu)

    @cached_property
    def a_x(self) -> np.ndarray:
        """a_x = (H⁻¹ Jᵀ u)ᵀ K_D (J_H⁺ u) (N) [1/s] for h1 = 1 (eqs. 33–35)."""
        return np.einsum("in,i,in->n", self.b, self.kd, self.w)

    @cached_property
    def K_T_u(self) -> np.ndarray:
        """K_T u, m×N [N s/m], K_T = (J K_D⁻¹ Jᵀ)⁻¹ (eq. 36)."""
        JKJ = np.einsum("ain,i,bin->abn", self.J, 1.0 / self.kd, self.J)
        return solve_spd(JKJ, np.broadcast_to(self.u[:, None], (self.u.size, self.J.shape[-1])))

    @cached_property
    def kt_uu(self) -> np.ndarray:
        """uᵀ K_T u (N) [N s/m] (eq. 36)."""
        return np.einsum("a,an->n", self.u, self.K_T_u)
