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
solution.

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

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

from .hermite import hermite_peak_batch
from .operational import operational_inertia, unit_direction

#: Substeps per control period at which the simulation looks for contact, peak and separation.
DEFAULT_SUBSTEPS = 8
#: Grid step of the continuous law (period 0) [s].
CONTINUOUS_STEP = 1.25e-4
#: Longest simulated time before giving up on a peak or a separation [s].
DEFAULT_HORIZON = 0.5
#: Spectral radius above which the sampled loop counts as unstable.
UNSTABLE_RADIUS = 1.0 + 1e-12


@dataclass(frozen=True)
class LinearImpact:
    """One impact as the linear model predicts it (times from the start of the simulation).

    Attributes:
        peak_penetration: largest x [m].
        time_of_peak: when it is reached [s].
        peak_force: K_e x at the peak [N] (ideal spring wall).
        contact_start: first time x > 0 [s] (0 when the tip starts on the wall moving in).
        contact_duration: contact start to separation [s]; ``math.inf`` when the tip has not
            left the wall within the horizon.
        separated: the tip left the wall within the horizon.
        separation_velocity: outward speed −ẋ at separation [m/s] (0 when not separated).
        restitution: separation_velocity / approach speed ẋ at contact onset.
    """

    peak_penetration: float
    time_of_peak: float
    peak_force: float
    contact_start: float
    contact_duration: float
    separated: bool
    separation_velocity: float
    restitution: float

    def as_dict(self) -> dict[str, float | bool | None]:
        """JSON-friendly dict (inf → None)."""
        out: dict[str, float | bool | None] = {}
        for key, value in self.__dict__.items():
            out[key] = None if isinstance(value, float) and not math.isfinite(value) else value
        return out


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
        J: tip Jacobian at θ₀, 2×n [m/rad].
        u: unit impact direction (= −n, into the wall).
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
        if H.shape != (n, n) or J.shape != (2, n):
            raise ValueError(f"H must be n×n and J 2×n, got {H.shape} and {J.shape}")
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
        u_arr = unit_direction(np.asarray(u, dtype=float), 2)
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
        *,
        h1: float,
        h2: float,
        wall_stiffness: float,
        period: float,
    ) -> SampledImpactModel:
        """The model at configuration q [rad] of an :class:`~impact_dynamics.arm.ArmModel`."""
        kin = arm.kinematics(np.asarray(q, dtype=float))  # type: ignore[attr-defined]
        return cls.from_matrices(
            kin.H,
            kin.J,
            u,
            kd,
            h1=h1,
            h2=h2,
            wall_stiffness=wall_stiffness,
            period=period,
        )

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
        self,
        dq0: np.ndarray | None = None,
        *,
        approach_speed: float = 0.1,
        initial_penetration: float = 0.0,
        horizon: float = DEFAULT_HORIZON,
        substeps: int = DEFAULT_SUBSTEPS,
    ) -> LinearImpact:
        """The impact from x = ``initial_penetration`` ≤ 0 with joint rates ``dq0``.

        Args:
            dq0: θ̇ at t = 0 [rad/s]; None for net motion only at ``approach_speed`` along u.
            approach_speed: tip speed into the wall [m/s] when dq0 is None.
            initial_penetration: x at t = 0 [m], ≤ 0 (0: the tip starts on the wall).
            horizon: longest simulated time [s].
            substeps: grid points per control period (or :data:`CONTINUOUS_STEP` for period 0)
                at which contact, peak and separation are bracketed before the exact search.

        Returns:
            the :class:`LinearImpact`; the first contact only (the simulation stops at the
            first separation).

        Raises:
            ValueError: bad arguments, or the tip never reaches the wall within the horizon.
        """
        n = self.n
        if dq0 is None:
            dq0 = self.net_approach(approach_speed)
        dq0 = np.asarray(dq0, dtype=float)
        if dq0.shape != (n,) or not np.all(np.isfinite(dq0)):
            raise ValueError(f"dq0 must be {n} finite values")
        if not (math.isfinite(initial_penetration) and initial_penetration <= 0.0):
            raise ValueError(f"initial_penetration must be <= 0, got {initial_penetration!r}")
        if substeps < 1 or not (math.isfinite(horizon) and horizon > 0.0):
            raise ValueError("substeps must be >= 1 and horizon > 0")
        h = self.period / substeps if self.held else CONTINUOUS_STEP
        generators = {s: self.generator(s) for s in (False, True)}
        steps = {s: expm(generators[s] * h) for s in (False, True)}
        c = self.c

        def observe(w: np.ndarray) -> tuple[float, float]:
            return float(w[0]), float(c @ w[1 : n + 1])

        def advance(w: np.ndarray, contact: bool, sigma: float) -> np.ndarray:
            return expm(generators[contact] * sigma) @ w

        def find(w: np.ndarray, contact: bool, which: int) -> float:
            """σ ∈ (0, h] where observable ``which`` (0: x, 1: ẋ) crosses zero."""
            return brentq(lambda s: observe(advance(w, contact, s))[which], 0.0, h, xtol=1e-16)

        w = np.zeros(2 * n + 1)
        w[0] = initial_penetration
        w[1 : n + 1] = dq0
        t = 0.0
        x, v = observe(w)
        contact = x >= 0.0 and v > 0.0
        if x >= 0.0 and not v > 0.0:
            raise ValueError("the tip is on the wall but not moving into it (x' <= 0)")
        contact_start = 0.0 if contact else math.nan
        speed_in = v if contact else math.nan
        peak, t_peak = (x, 0.0) if contact else (-math.inf, math.nan)
        peak_found = False
        per_period = substeps if self.held else 0
        count = math.ceil(horizon / h)
        for i in range(count):
            if per_period and i % per_period == 0:
                w[n + 1 :] = -self.D @ w[1 : n + 1]  # the controller samples and holds
            w_next = steps[contact] @ w
            x0, v0 = observe(w)
            x1, v1 = observe(w_next)
            if not contact:
                if x1 > 0.0:  # contact onset inside this substep
                    sigma = find(w, False, 0)
                    w_on = advance(w, False, sigma)
                    w_on[0] = 0.0
                    contact, contact_start = True, t + sigma
                    speed_in = observe(w_on)[1]
                    peak, t_peak = 0.0, contact_start
                    w_next = advance(w_on, True, h - sigma)
                    x1, v1 = observe(w_next)
                w, t = w_next, t + h
                continue
            if not peak_found and v0 > 0.0 >= v1:
                sigma = find(w, True, 1)
                x_peak = observe(advance(w, True, sigma))[0]
                if x_peak > peak:
                    peak, t_peak = x_peak, t + sigma
                peak_found = True
            elif x1 > peak:
                peak, t_peak = x1, t + h
            if x1 <= 0.0 < x0:  # separation inside this substep
                sigma = find(w, True, 0)
                v_out = -observe(advance(w, True, sigma))[1]
                t_end = t + sigma
                return LinearImpact(
                    peak_penetration=peak,
                    time_of_peak=t_peak,
                    peak_force=self.wall_stiffness * peak,
                    contact_start=contact_start,
                    contact_duration=t_end - contact_start,
                    separated=True,
                    separation_velocity=max(v_out, 0.0),
                    restitution=max(v_out, 0.0) / speed_in,
                )
            w, t = w_next, t + h
        if not contact:
            raise ValueError(f"the tip does not reach the wall within {horizon} s")
        return LinearImpact(
            peak_penetration=peak,
            time_of_peak=t_peak,
            peak_force=self.wall_stiffness * peak,
            contact_start=contact_start,
            contact_duration=math.inf,
            separated=False,
            separation_velocity=0.0,
            restitution=0.0,
        )


def peak_penetration_sampled_batch(
    H: np.ndarray,
    J: np.ndarray,
    u: np.ndarray,
    kd: Sequence[float],
    *,
    h1: float,
    h2: float,
    wall_stiffness: float,
    approach_speed: float,
    period: float,
    substeps: int = DEFAULT_SUBSTEPS,
    horizon: float = DEFAULT_HORIZON,
) -> np.ndarray:
    """Peak penetration [m] of the linear model for N configurations at once (net-only approach).

    The batch form of :meth:`SampledImpactModel.simulate` for the peak alone: the same
    generator, stepped with one batched matrix exponential per substep, the peak located by
    the cubic Hermite through the two substeps around it (error ≈ (ωh)⁴/384 of the peak,
    ~1e-7 here) instead of the exact root search. Configurations whose peak is not reached
    within ``horizon``, or that are singular, give NaN.

    Args:
        H: N×n×n joint inertia; J: N×2×n tip Jacobians; u: unit impact direction.
    """
    H = np.asarray(H, dtype=float)
    J = np.asarray(J, dtype=float)
    count, n = H.shape[0], H.shape[1]
    kd_arr = np.asarray(kd, dtype=float)
    u = np.asarray(u, dtype=float)
    out = np.full(count, np.nan)
    if count == 0:
        return out
    with np.errstate(all="ignore"):
        H_inv = np.linalg.inv(H)
        HiJt = H_inv @ np.swapaxes(J, 1, 2)
        M_inv = J @ HiJt
        M = np.linalg.inv(M_inv)
        J_H_pinv = HiJt @ M
        P = np.swapaxes(J, 1, 2) @ np.swapaxes(J_H_pinv, 1, 2)
        eye = np.eye(n)[None]
        D = (h1 * P + h2 * (eye - P)) * kd_arr[None, None, :]
        c = np.einsum("i,kij->kj", u, J)
    ok = np.all(np.isfinite(D.reshape(count, -1)), axis=1) & np.all(
        np.isfinite(H_inv.reshape(count, -1)), axis=1
    )
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return out
    H_inv, D, c, J_H_pinv = H_inv[idx], D[idx], c[idx], J_H_pinv[idx]
    k = idx.size
    held = period > 0.0
    h = period / substeps if held else CONTINUOUS_STEP
    size = 2 * n + 1
    G = np.zeros((k, size, size))
    G[:, 0, 1 : n + 1] = c
    G[:, 1 : n + 1, 0] = -wall_stiffness * np.einsum("kij,kj->ki", H_inv, c)
    if not held:
        G[:, 1 : n + 1, 1 : n + 1] = -H_inv @ D
    G[:, 1 : n + 1, n + 1 :] = H_inv
    E = expm(G * h)
    w = np.zeros((k, size))
    w[:, 1 : n + 1] = J_H_pinv @ (approach_speed * u)
    peaks = np.full(k, np.nan)
    todo = np.ones(k, dtype=bool)
    for i in range(math.ceil(horizon / h)):
        if held and i % substeps == 0:
            w[:, n + 1 :] = -np.einsum("kij,kj->ki", D, w[:, 1 : n + 1])
        w_next = np.einsum("kij,kj->ki", E, w)
        v0 = np.einsum("kj,kj->k", c, w[:, 1 : n + 1])
        v1 = np.einsum("kj,kj->k", c, w_next[:, 1 : n + 1])
        turn = todo & (v0 > 0.0) & (v1 <= 0.0)
        if np.any(turn):
            _, x_peak = hermite_peak_batch(w[turn, 0], v0[turn], w_next[turn, 0], v1[turn], h)
            peaks[turn] = x_peak
            todo &= ~turn
            if not np.any(todo):
                break
        w = w_next
    out[idx] = peaks
    return out
