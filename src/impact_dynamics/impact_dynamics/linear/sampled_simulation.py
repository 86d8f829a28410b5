"""Time stepping of the sampled linear impact model (:mod:`.sampled_impact`): one impact
simulated exactly, and the peak penetration of many configurations at once.

:func:`simulate_impact` steps w = (x, θ̇, τ) by the exact solution w(t + σ) = expm(G σ) w(t)
of ẇ = G w (G of :meth:`.SampledImpactModel.generator`, eqs. 16–20 held over the control
period T, or continuous for T = 0), the held torque reset to τ = −D θ̇ at every t_k = k T; contact
onset (x = 0), the peak (ẋ = 0) and separation are found inside each substep by a root search
on that exact solution. :func:`peak_penetration_sampled_batch` is its batch form for the peak
alone (net-only approach), the peak located by a cubic Hermite. Units: x [m], θ̇ [rad/s],
τ [N m], times [s], forces [N].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol, TypedDict

import numpy as np
from scipy.linalg import expm

from ..conditions import ImpactConditions
from .contact_events import ContactEvents, LinearImpact
from .hermite import hermite_peak_batch

#: Substeps per control period at which the simulation looks for contact, peak and separation.
DEFAULT_SUBSTEPS = 8
#: Grid step of the continuous law (period 0) [s].
CONTINUOUS_STEP = 1.25e-4
#: Longest simulated time before giving up on a peak or a separation [s].
DEFAULT_HORIZON = 0.5


class LinearImpactModel(Protocol):
    """What :func:`simulate_impact` steps: the generator G of ẇ = G w, w = (x, θ̇, τ), the
    held law's gain D (τ = −D θ̇ at every t_k) and the row c (x = c δθ). Implemented by
    :class:`.sampled_impact.SampledImpactModel` (which this module does not import: the model
    depends on its stepping, not the other way round)."""

    D: np.ndarray
    c: np.ndarray
    period: float
    wall_stiffness: float

    @property
    def n(self) -> int:
        """Number of joints."""

    @property
    def held(self) -> bool:
        """True for the sampled law (period > 0)."""

    def generator(self, contact: bool) -> np.ndarray:
        """G in contact or free."""

    def net_approach(self, speed: float) -> np.ndarray:
        """θ̇ [rad/s] of a net-only approach at tip speed ``speed`` [m/s] along u."""


class SimulationOptions(TypedDict, total=False):
    """The optional keyword arguments of :func:`simulate_impact` (its defaults when left out):
    approach_speed [m/s], initial_penetration [m], horizon [s], substeps."""

    approach_speed: float
    initial_penetration: float
    horizon: float
    substeps: int


def simulate_impact(
    model: LinearImpactModel,
    dq0: np.ndarray | None = None,
    *,
    approach_speed: float = 0.1,
    initial_penetration: float = 0.0,
    horizon: float = DEFAULT_HORIZON,
    substeps: int = DEFAULT_SUBSTEPS,
) -> LinearImpact:
    """The impact of ``model`` from x = ``initial_penetration`` ≤ 0 with joint rates ``dq0``
    (:meth:`SampledImpactModel.simulate <.sampled_impact.SampledImpactModel.simulate>`).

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
    n = model.n
    if dq0 is None:
        dq0 = model.net_approach(approach_speed)
    dq0 = np.asarray(dq0, dtype=float)
    if dq0.shape != (n,) or not np.all(np.isfinite(dq0)):
        raise ValueError(f"dq0 must be {n} finite values")
    if not (math.isfinite(initial_penetration) and initial_penetration <= 0.0):
        raise ValueError(f"initial_penetration must be <= 0, got {initial_penetration!r}")
    if substeps < 1 or not (math.isfinite(horizon) and horizon > 0.0):
        raise ValueError("substeps must be >= 1 and horizon > 0")
    h = model.period / substeps if model.held else CONTINUOUS_STEP
    generators = {s: model.generator(s) for s in (False, True)}
    steps = {s: expm(generators[s] * h) for s in (False, True)}
    c = model.c

    def observe(w: np.ndarray) -> tuple[float, float]:
        return float(w[0]), float(c @ w[1 : n + 1])

    def advance(w: np.ndarray, contact: bool, sigma: float) -> np.ndarray:
        return expm(generators[contact] * sigma) @ w

    def find(w: np.ndarray, contact: bool, which: int) -> float:
        """σ ∈ (0, h] where observable ``which`` (0: x, 1: ẋ) crosses zero."""
        from scipy.optimize import brentq  # lazily: SciPy.optimize is 0.3 s of every import

        return brentq(lambda s: observe(advance(w, contact, s))[which], 0.0, h, xtol=1e-16)

    w = np.zeros(2 * n + 1)
    w[0] = initial_penetration
    w[1 : n + 1] = dq0
    events = ContactEvents(model.wall_stiffness, *observe(w))
    flows = (observe, advance, find)
    per_period = substeps if model.held else 0
    t = 0.0
    for i in range(math.ceil(horizon / h)):
        if per_period and i % per_period == 0:
            w[n + 1 :] = -model.D @ w[1 : n + 1]  # the controller samples and holds
        w, impact = events.substep(w, steps[events.contact] @ w, t, h, flows, _on_the_wall)
        if impact is not None:
            return impact
        t += h
    return events.unseparated(horizon)


def _on_the_wall(w: np.ndarray) -> None:
    """At contact onset the state's x is 0 exactly (not the root search's rounding)."""
    w[0] = 0.0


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
    gate: BatchGate | None = None,
) -> np.ndarray:
    """Peak penetration [m] of the linear model for N configurations at once (net-only approach).

    The batch form of :meth:`SampledImpactModel.simulate` for the peak alone: the same
    generator, stepped with one batched matrix exponential per substep, the peak located by
    the cubic Hermite through the two substeps around it (error ≈ (ωh)⁴/384 of the peak,
    ~1e-7 here) instead of the exact root search. Configurations whose peak is not reached
    within ``horizon``, or that are singular, give NaN.

    With ``gate`` (:class:`BatchGate`) the held torque is the controller's as it runs: zero
    damping until the first sample whose wall force K_e x exceeds the threshold
    (``on_contact``), the first period (1 − φ) T long, and the damping saturated net-first
    within the limits left beside the gravity torque (which the compensation cancels in the
    dynamics). Without it (or for period 0) the law is always on and unlimited.

    Args:
        H: N×n×n joint inertia; J: N×m×n tip Jacobians; u: unit impact direction (m).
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
        D_net = h1 * P * kd_arr[None, None, :]  # the parts, for the saturation
        D_null = h2 * (eye - P) * kd_arr[None, None, :]
        c = np.einsum("i,kij->kj", u, J)
    ok = np.all(np.isfinite(D.reshape(count, -1)), axis=1) & np.all(
        np.isfinite(H_inv.reshape(count, -1)), axis=1
    )
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return out
    H_inv, D, c, J_H_pinv = H_inv[idx], D[idx], c[idx], J_H_pinv[idx]
    D_net, D_null = D_net[idx], D_null[idx]
    k = idx.size
    held = period > 0.0
    gate = gate if held else None
    h = period / substeps if held else CONTINUOUS_STEP
    size = 2 * n + 1
    G = np.zeros((k, size, size))
    G[:, 0, 1 : n + 1] = c
    G[:, 1 : n + 1, 0] = -wall_stiffness * np.einsum("kij,kj->ki", H_inv, c)
    if not held:
        G[:, 1 : n + 1, 1 : n + 1] = -H_inv @ D
    G[:, 1 : n + 1, n + 1 :] = H_inv
    E = expm(G * h)
    first = gate is not None and gate.contact_phase > 0.0
    h0 = (1.0 - gate.contact_phase) * h if first and gate is not None else h
    E0 = expm(G * h0) if first else E
    limits = None if gate is None else gate.damping_limits(idx, n)
    active = np.full(k, gate is None or gate.activation == "always")
    w = np.zeros((k, size))
    w[:, 1 : n + 1] = J_H_pinv @ (approach_speed * u)
    peaks = np.full(k, np.nan)
    todo = np.ones(k, dtype=bool)
    for i in range(math.ceil(horizon / h)):
        if held and i % substeps == 0:
            if gate is not None and i > 0:
                active |= wall_stiffness * w[:, 0] > gate.contact_force_threshold
            dq = w[:, 1 : n + 1]
            if limits is None:
                tau = -np.einsum("kij,kj->ki", D, dq)
            else:
                tau = _saturate_net_first_batch(
                    -np.einsum("kij,kj->ki", D_net, dq),
                    -np.einsum("kij,kj->ki", D_null, dq),
                    limits,
                )
            w[:, n + 1 :] = np.where(active[:, None], tau, 0.0)
        step, dt = (E0, h0) if i < substeps and first else (E, h)
        w_next = np.einsum("kij,kj->ki", step, w)
        v0 = np.einsum("kj,kj->k", c, w[:, 1 : n + 1])
        v1 = np.einsum("kj,kj->k", c, w_next[:, 1 : n + 1])
        turn = todo & (v0 > 0.0) & (v1 <= 0.0)
        if np.any(turn):
            _, x_peak = hermite_peak_batch(w[turn, 0], v0[turn], w_next[turn, 0], v1[turn], dt)
            peaks[turn] = x_peak
            todo &= ~turn
            if not np.any(todo):
                break
        w = w_next
    out[idx] = peaks
    return out


class BatchGate(NamedTuple):
    """The controller as it runs, for :func:`peak_penetration_sampled_batch`: its gate
    (``activation``, the contact force threshold [N]), the onset phase φ ∈ [0, 1), the torque
    limits [N m] (None: none) and the gravity torque G(θ) of each configuration (N×n [N m],
    None: no gravity), whose compensation uses up part of the limits."""

    activation: str
    contact_force_threshold: float
    contact_phase: float = 0.0
    torque_limit: tuple[float, ...] | None = None
    gravity_torque: np.ndarray | None = None

    @classmethod
    def for_conditions(
        cls, conditions: ImpactConditions, gravity_torque: np.ndarray | None = None
    ) -> BatchGate:
        """The gate, phase and limits of an impact's conditions, with the gravity torque of
        each configuration (N×n [N m]; None: no gravity)."""
        return cls(
            conditions.activation,
            conditions.contact_force_threshold,
            conditions.contact_phase,
            conditions.torque_limit,
            gravity_torque,
        )

    def damping_limits(self, rows: np.ndarray, n: int) -> np.ndarray | None:
        """The limits left for the damping beside |G| at the configurations ``rows`` (k×n),
        as the controller's :func:`..law.held_command.damping_limits`; None without limits."""
        if self.torque_limit is None:
            return None
        limits = np.broadcast_to(np.asarray(self.torque_limit, dtype=float), (rows.size, n))
        if self.gravity_torque is None:
            return np.array(limits)
        return np.maximum(limits - np.abs(self.gravity_torque[rows]), 1e-9 * limits)


def _saturate_net_first_batch(net: np.ndarray, null: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """The command of :func:`..law.saturation.saturate_net_first` for k rows at once (k×n
    torques and limits [N m]): the null part scaled down first, then the net part."""
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = np.minimum(
            1.0, np.min(np.where(np.abs(net) > limits, limits / np.abs(net), 1.0), axis=1)
        )
        up = (null > 0.0) & (net + null > limits)
        down = (null < 0.0) & (net + null < -limits)
        beta_j = np.where(up, (limits - net) / null, np.where(down, (limits + net) / -null, 1.0))
    beta = np.where(alpha < 1.0, 0.0, np.min(beta_j, axis=1))
    return np.clip(alpha[:, None] * net + beta[:, None] * null, -limits, limits)
