"""The sampled linear impact model: joint space at the contact configuration, the controller's
torque held over each control period (beyond the paper's 1-D model, eq. 35).

During an impact of a fraction of a millimetre the arm barely moves, so at the contact
configuration θ₀ (tip on the wall, impact direction u = −n, H and J taken at θ₀) its motion is
linear to high accuracy:

    H δθ̈ + Jᵀ u K_e uᵀ J δθ = τ     in contact (x = uᵀ J δθ > 0),
    H δθ̈ = τ                         free (x ≤ 0),

with the Coriolis torque (quadratic in θ̇) dropped. The torque is the controller's law of
eqs. 16–20, linear in θ̇ at θ₀:

    τ = h1 P τ_D + h2 (I − P) τ_D = −D θ̇,   τ_D = −K_D θ̇,   P = Jᵀ J_H⁺ᵀ,
    D = (h1 P + h2 (I − P)) K_D,

applied either as the 1 kHz controller does, sampled at t_k = k T and held over [t_k, t_k + T)
(``period`` T > 0), or continuously (``period`` = 0, the paper's analysis). Only x enters the
wall force, so the state is y = (x, θ̇) ∈ ℝⁿ⁺¹ (ẋ = c θ̇ with the row c = uᵀ J [m/rad]) and, with
the held torque appended, w = (x, θ̇, τ) obeys ẇ = G w with

    G = [[0,             c,        0  ],
         [−s K_e H⁻¹ cᵀ, −H⁻¹ D_c, H⁻¹],
         [0,             0,        0  ]],   s = 1 in contact, 0 free,

D_c = D for the continuous law and 0 for the held one (whose τ is reset to −D θ̇ at every t_k).
w(t + σ) = expm(G σ) w(t) is exact (scipy.linalg.expm): no integration error. Contact onset,
the peak (ẋ = 0) and separation are found inside each substep by a root search on that exact
solution (the time stepping, and its batch form for the peak alone: :mod:`.sampled_simulation`).

What the model keeps that eq. 35 drops: the hold (the controller reacts 1 ms late on average),
the null motion that the null damping h2 (I − P) K_D θ̇ drives (it feeds back into x through
the net damping), and the tangential sliding of the tip along the frictionless wall (the
off-diagonal terms of A and M⁻¹). Switching them off one at a time (``period`` = 0, then h2 = 0,
then the 1-D model) splits the 1-D model's error into these causes (:mod:`.error_budget`).

The stability of the sampled loop: in contact the one-period map of y is
F = E_yy − E_yτ D S (E = expm(G T), S picks θ̇); its spectral radius ρ(F) < 1 is the condition
for the 1 kHz loop to be stable (:meth:`SampledImpactModel.spectral_radius`);
:mod:`.sampled_stability` finds the largest h1 for which it holds at a configuration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypedDict, Unpack

import numpy as np
from scipy.linalg import expm

from ..law.operational import operational_inertia, unit_direction
from .sampled_simulation import LinearImpact, SimulationOptions, simulate_impact

#: Spectral radius above which the sampled loop counts as unstable.
UNSTABLE_RADIUS = 1.0 + 1e-12


class ModelGains(TypedDict):
    """The keyword arguments of :meth:`SampledImpactModel.from_matrices` besides the matrices:
    h1, h2 (eqs. 18–19), wall_stiffness K_e [N/m], period T [s] (0: the continuous law)."""

    h1: float
    h2: float
    wall_stiffness: float
    period: float


def damping_gain(
    J: np.ndarray, H_inv: np.ndarray, kd: Sequence[float], h1: float, h2: float
) -> np.ndarray:
    """D [N m s/rad] with τ = −D θ̇ the scaled damping torque of eqs. 16–20 at one θ.

    D = (h1 P + h2 (I − P)) K_D with P = Jᵀ J_H⁺ᵀ (eq. 17), J_H⁺ = H⁻¹ Jᵀ M (eq. 6).

    Raises:
        SingularConfigurationError: J H⁻¹ Jᵀ is singular.
    """
    op = operational_inertia(J, H_inv)
    n = J.shape[1]
    P = J.T @ op.J_H_pinv.T
    return (h1 * P + h2 * (np.eye(n) - P)) * np.asarray(kd, dtype=float)[None, :]


def _generator(
    H_inv: np.ndarray, c: np.ndarray, D: np.ndarray, stiffness: float, contact: bool, held: bool
) -> np.ndarray:
    """G of ẇ = G w, w = (x, θ̇, τ) (see the module docstring)."""
    n = c.size
    G = np.zeros((2 * n + 1, 2 * n + 1))
    G[0, 1 : n + 1] = c
    if contact:
        G[1 : n + 1, 0] = -stiffness * (H_inv @ c)
    if not held:
        G[1 : n + 1, 1 : n + 1] = -H_inv @ D
    G[1 : n + 1, n + 1 :] = H_inv
    return G


@dataclass(frozen=True)
class SampledImpactModel:
    """The linear impact model at one contact configuration (see the module docstring).

    Build it with :meth:`from_matrices` or :meth:`from_arm`.

    Attributes:
        H: joint inertia at θ₀, n×n [kg m²].
        J: tip Jacobian at θ₀, m×n [m/rad] (m = 2: the plane of a planar arm; 3: space).
        u: unit impact direction (= −n, into the wall), m values.
        kd: diagonal of K_D [N m s/rad].
        h1, h2: net and null scales (eqs. 18–19).
        wall_stiffness: K_e [N/m] (ideal spring wall).
        period: control period T [s]; 0 for the continuous law.
        D: the damping gain of :func:`damping_gain`.
        c: the row uᵀ J [m/rad] (x = c δθ).
    """

    H: np.ndarray
    J: np.ndarray
    u: np.ndarray
    kd: tuple[float, ...]
    h1: float
    h2: float
    wall_stiffness: float
    period: float
    D: np.ndarray
    c: np.ndarray
    H_inv: np.ndarray

    @classmethod
    def from_matrices(
        cls,
        H: np.ndarray,
        J: np.ndarray,
        u: Sequence[float],
        kd: Sequence[float],
        *,
        h1: float,
        h2: float,
        wall_stiffness: float,
        period: float,
    ) -> SampledImpactModel:
        """The model for H, J at the contact configuration.

        Raises:
            ValueError: non-finite or out-of-range values (h1, h2 ≥ 0, K_e > 0, T ≥ 0,
                K_D > 0), or a singular configuration.
        """
        H = np.asarray(H, dtype=float)
        J = np.asarray(J, dtype=float)
        n = H.shape[0]
        if H.shape != (n, n) or J.ndim != 2 or J.shape[1] != n or not 1 <= J.shape[0] <= 3:
            raise ValueError(f"H must be n×n and J m×n (m ≤ 3), got {H.shape} and {J.shape}")
        if not (np.all(np.isfinite(H)) and np.all(np.isfinite(J))):
            raise ValueError("H and J must be finite")
        kd_t = tuple(float(v) for v in kd)
        if len(kd_t) != n or not all(math.isfinite(v) and v > 0.0 for v in kd_t):
            raise ValueError(f"kd must be {n} finite values > 0, got {list(kd)}")
        for name, value in (("h1", h1), ("h2", h2), ("period", period)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        if not (math.isfinite(wall_stiffness) and wall_stiffness > 0.0):
            raise ValueError(f"wall_stiffness must be finite and > 0, got {wall_stiffness!r}")
        u_arr = unit_direction(np.asarray(u, dtype=float), J.shape[0])
        H_inv = np.linalg.inv(H)
        H_inv = 0.5 * (H_inv + H_inv.T)
        D = damping_gain(J, H_inv, kd_t, float(h1), float(h2))
        return cls(
            H=H,
            J=J,
            u=u_arr,
            kd=kd_t,
            h1=float(h1),
            h2=float(h2),
            wall_stiffness=float(wall_stiffness),
            period=float(period),
            D=D,
            c=u_arr @ J,
            H_inv=H_inv,
        )

    @classmethod
    def from_arm(
        cls,
        arm: object,
        q: np.ndarray,
        u: Sequence[float],
        kd: Sequence[float],
        **gains: Unpack[ModelGains],
    ) -> SampledImpactModel:
        """The model at configuration q [rad] of an :class:`~impact_dynamics.model.arm.ArmModel`;
        ``gains`` (h1, h2, wall_stiffness, period, all required) as for :meth:`from_matrices`.
        """
        kin = arm.kinematics(np.asarray(q, dtype=float))  # type: ignore[attr-defined]
        return cls.from_matrices(kin.H, kin.J, u, kd, **gains)

    def with_gains(
        self, *, h1: float | None = None, h2: float | None = None, period: float | None = None
    ) -> SampledImpactModel:
        """The same configuration and wall with some of h1, h2, period changed."""
        return SampledImpactModel.from_matrices(
            self.H,
            self.J,
            self.u,
            self.kd,
            h1=self.h1 if h1 is None else h1,
            h2=self.h2 if h2 is None else h2,
            wall_stiffness=self.wall_stiffness,
            period=self.period if period is None else period,
        )

    # --- pieces ------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of joints."""
        return self.c.size

    @property
    def held(self) -> bool:
        """True for the sampled law (period > 0)."""
        return self.period > 0.0

    def generator(self, contact: bool) -> np.ndarray:
        """G of ẇ = G w, w = (x, θ̇, τ), in contact or free."""
        return _generator(self.H_inv, self.c, self.D, self.wall_stiffness, contact, self.held)

    def net_approach(self, speed: float) -> np.ndarray:
        """θ̇ = J_H⁺ (v u) [rad/s]: tip speed v [m/s] along u with net motion only."""
        op = operational_inertia(self.J, self.H_inv)
        return op.J_H_pinv @ (float(speed) * self.u)

    def closed_loop(self, contact: bool = True) -> np.ndarray:
        """The one-period map of y = (x, θ̇) under the held law, (n+1)×(n+1).

        F = E_yy − E_yτ D S with E = expm(G T). For the continuous law (period 0) the
        generator of y instead (ẏ = G_yy y).
        """
        n = self.n
        G = self.generator(contact)
        if not self.held:
            return G[: n + 1, : n + 1]
        E = expm(G * self.period)
        reset = np.zeros((n, n + 1))
        reset[:, 1:] = -self.D
        return E[: n + 1, : n + 1] + E[: n + 1, n + 1 :] @ reset

    def spectral_radius(self, contact: bool = True) -> float:
        """ρ of the held loop's one-period map (< 1: stable); for period 0, exp(T·max Re λ)
        is not defined, so the largest real part's sign decides: 1 + max Re λ (< 1: stable).

        Free flight (contact False) has marginal position modes x and is judged on θ̇ alone.
        """
        F = self.closed_loop(contact)
        if not contact:
            F = F[1:, 1:]
        eig = np.linalg.eigvals(F)
        if not self.held:
            return float(1.0 + np.max(eig.real))
        return float(np.max(np.abs(eig)))

    # --- simulation ----------------------------------------------------------------------
    def simulate(
        self, dq0: np.ndarray | None = None, **options: Unpack[SimulationOptions]
    ) -> LinearImpact:
        """The impact from x = ``initial_penetration`` ≤ 0 with joint rates ``dq0`` [rad/s]:
        :func:`.sampled_simulation.simulate_impact` of this model (arguments, result, errors).
        """
        return simulate_impact(self, dq0, **options)
