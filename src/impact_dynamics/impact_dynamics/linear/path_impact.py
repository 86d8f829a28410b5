"""The sampled impact model linearised again at every control period along its own path, the
held torque saturated as the controller saturates it (beyond the paper's 1-D model, eq. 35).

The model of :mod:`.sampled_impact` is linearised once, at the contact configuration θ₀. Its
residual error on the Panda (up to +0.66 % of the peak at configurations of the planner's
self-motion sweep) is not one term but the terms of second order in the joint motion, which
partly cancel: the curvature of the penetration x(θ) (x = uᵀ(p(θ) − p(θ₀)) is not linear in
δθ), the Coriolis and centripetal torque C(θ, θ̇) θ̇ (eq. 21, quadratic in θ̇) and the change
of H(θ) and J(θ) during contact. Adding one of them alone (the Coriolis torque, say) makes
the prediction worse; they have to be kept together.

Here the held period is the unit of linearisation. At each sample t_k = k T the state
(θ_k, θ̇_k) is known and the command is the controller's: the damping of eqs. 16–20 at θ_k
(:func:`..law.damping_nd.damping_cycle`) saturated net-first
(:func:`..law.saturation.saturate_net_first`, the controller's function), held over
[t_k, t_k + T). Over that period eq. 21 with the wall force is linearised about (θ_k, θ̇_k):

    δθ̈ = a + A_θ δθ + A_θ̇ (θ̇ − θ̇_k) − s K_e H⁻¹ cᵀ c δθ,    δθ = θ − θ_k,
    x = x_k + c δθ,   c = uᵀ J(θ_k),   x_k = x(θ_k) (exact forward kinematics),

with a = θ̈(θ_k, θ̇_k, τ_k − s K_e x_k cᵀ) from Pinocchio's ``aba`` and A_θ, A_θ̇ its
derivatives (``computeABADerivatives``: the Coriolis terms and the change of H⁻¹), s = 1 in
contact. The affine state z = (δθ, θ̇, 1) obeys ż = G_k z, solved exactly by expm(G_k σ);
contact onset, the peak and separation are found inside each period by a root search on that
solution, as in :mod:`.sampled_simulation`. The result is the same :class:`LinearImpact`.

What is left is of second order within one period (δθ over 1 ms) instead of over the whole
contact, and the saturated impacts are modelled too: the held torque is clipped per period by
the same function, so the model is piecewise linear in time. The controller's gravity
compensation is not modelled: arms with gravity are refused. Units: θ [rad], θ̇ [rad/s],
τ [N m], x [m], times [s].
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import pinocchio as pin
from scipy.linalg import expm

from ..law.damping_nd import damping_cycle
from ..law.operational import operational_inertia, unit_direction
from ..law.saturation import saturate_net_first
from ..model.arm import ArmModel, Kinematics
from .contact_events import ContactEvents, LinearImpact
from .sampled_simulation import DEFAULT_HORIZON, DEFAULT_SUBSTEPS


@dataclass(frozen=True)
class PathImpact:
    """The path model's impact and how often its held torque was saturated.

    Attributes:
        impact: the :class:`LinearImpact` (times from the start of the simulation).
        saturated_periods: control periods whose command was saturated (net or null part cut).
    """

    impact: LinearImpact
    saturated_periods: int


@dataclass(frozen=True)
class PathImpactModel:
    """The impact of ``arm`` from θ₀ against a wall through its tip with normal −u, under the
    1 kHz held law, linearised at every period (see the module docstring).

    Attributes:
        arm: the arm (no gravity); its Pinocchio ``data`` is used as scratch.
        q0: the contact configuration θ₀ [rad] (the tip on the wall).
        u: unit impact direction (= −n, into the wall), m values.
        kd: diagonal of K_D [N m s/rad].
        h1, h2: net and null scales (eqs. 18–19).
        wall_stiffness: K_e [N/m] (ideal spring wall).
        period: control period T [s], > 0.
        torque_limit: per-joint limits [N m] of the saturation; None: no limit.
    """

    arm: ArmModel
    q0: np.ndarray
    u: np.ndarray
    kd: tuple[float, ...]
    h1: float
    h2: float
    wall_stiffness: float
    period: float
    torque_limit: tuple[float, ...] | None = None

    @classmethod
    def create(
        cls,
        arm: ArmModel,
        q0: np.ndarray,
        u: Sequence[float],
        kd: Sequence[float],
        *,
        h1: float,
        h2: float,
        wall_stiffness: float,
        period: float,
        torque_limit: Sequence[float] | None = None,
    ) -> PathImpactModel:
        """The model, its arguments checked.

        Raises:
            ValueError: an arm with gravity, wrong sizes, non-finite or out-of-range values
                (h1, h2 ≥ 0, K_e > 0, T > 0, K_D > 0, limits > 0).
        """
        if np.any(np.asarray(arm.model.gravity.linear) != 0.0):
            raise ValueError("the path model leaves out gravity compensation: zero gravity only")
        q = np.array(q0, dtype=float)
        n = arm.n
        kd_t = tuple(float(v) for v in kd)
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q0 must be {n} finite values")
        if len(kd_t) != n or not all(math.isfinite(v) and v > 0.0 for v in kd_t):
            raise ValueError(f"kd must be {n} finite values > 0, got {list(kd)}")
        for name, value in (("h1", h1), ("h2", h2)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        for name, value in (("wall_stiffness", wall_stiffness), ("period", period)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        limits = None if torque_limit is None else tuple(float(v) for v in torque_limit)
        if limits is not None and (
            len(limits) != n or not all(math.isfinite(v) and v > 0.0 for v in limits)
        ):
            raise ValueError(f"torque_limit must be {n} finite values > 0, got {torque_limit}")
        return cls(
            arm=arm,
            q0=q,
            u=unit_direction(np.asarray(u, dtype=float), arm.m),
            kd=kd_t,
            h1=float(h1),
            h2=float(h2),
            wall_stiffness=float(wall_stiffness),
            period=float(period),
            torque_limit=limits,
        )

    def net_approach(self, speed: float) -> np.ndarray:
        """θ̇ = J_H⁺ (v u) [rad/s] at θ₀: tip speed v [m/s] along u, net motion only."""
        kin = self.arm.kinematics(self.q0)
        return operational_inertia(kin.J, kin.H_inv).J_H_pinv @ (float(speed) * self.u)

    # --- one period ----------------------------------------------------------------------
    def held_command(
        self, q: np.ndarray, dq: np.ndarray, kin: Kinematics | None = None
    ) -> tuple[np.ndarray, bool]:
        """The controller's command at (θ, θ̇): eqs. 16–20 saturated net-first, and whether
        it was saturated (no limit: the unsaturated sum). ``kin``: ``arm.kinematics(q)``, when
        the caller has it."""
        kin = self.arm.kinematics(q) if kin is None else kin
        cycle = damping_cycle(kin.J, kin.H_inv, np.asarray(self.kd), dq, self.h1, self.h2, self.u)
        if self.torque_limit is None:
            return np.add(cycle.net, cycle.null), False
        sat = saturate_net_first(cycle.net, cycle.null, self.torque_limit)
        return np.asarray(sat.command), sat.saturated

    def period_generators(
        self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, kin: Kinematics | None = None
    ) -> tuple[Mapping[bool, np.ndarray], np.ndarray, float]:
        """G_k free and in contact (keys False, True) of ż = G_k z, z = (δθ, θ̇, 1), for the
        period from (θ, θ̇) = (θ_k, θ̇_k) with τ held; and c = uᵀ J(θ_k) [m/rad], x_k [m].

        Each G_k is computed when first looked up: most periods of an impact are wholly free
        or wholly in contact and need one of the two (``kin``: ``arm.kinematics(q)``, when the
        caller has it)."""
        kin = self.arm.kinematics(q) if kin is None else kin
        c = self.u @ kin.J
        x_k = float(self.u @ (kin.tip - self._tip0))
        return _Generators(self, q, dq, tau, kin, c, x_k), c, x_k

    @cached_property
    def _tip0(self) -> np.ndarray:
        """The tip at θ₀ [m] (task axes), computed once."""
        return self.arm.tip_position(self.q0)

    # --- simulation ----------------------------------------------------------------------
    def simulate(
        self,
        dq0: np.ndarray | None = None,
        *,
        approach_speed: float = 0.1,
        horizon: float = DEFAULT_HORIZON,
        substeps: int = DEFAULT_SUBSTEPS,
        window: float | None = None,
    ) -> PathImpact:
        """The impact from θ₀ (tip on the wall) with joint rates ``dq0`` [rad/s] (None: net
        motion only at ``approach_speed`` [m/s] along u), until the first separation or
        ``horizon`` [s]; contact, peak and separation bracketed on ``substeps`` per period.
        With ``window`` [s], the motion is followed to t = window whatever happens (a
        simulated window of that length): the peak is the largest penetration of every contact
        in it, the other figures the first contact's.

        Raises:
            ValueError: bad arguments, or the tip never reaches the wall within the horizon.
        """
        return _simulate(self, dq0, approach_speed, horizon, substeps, window)


class _Generators(dict[bool, np.ndarray]):
    """G_k free (False) and in contact (True) of one period, each computed on first look-up
    (:meth:`PathImpactModel.period_generators`)."""

    def __init__(
        self,
        model: PathImpactModel,
        q: np.ndarray,
        dq: np.ndarray,
        tau: np.ndarray,
        kin: Kinematics,
        c: np.ndarray,
        x_k: float,
    ) -> None:
        super().__init__()
        self._model, self._q, self._dq, self._tau = model, q, dq, tau
        self._kin, self._c, self._x_k = kin, c, x_k

    def __missing__(self, contact: bool) -> np.ndarray:
        made = self[contact] = self._generator(bool(contact))
        return made

    def _generator(self, contact: bool) -> np.ndarray:
        model, q, dq, tau = self._model, self._q, self._dq, self._tau
        arm, n, c = model.arm, model.arm.n, self._c
        wall = -model.wall_stiffness * self._x_k * c if contact else np.zeros(n)
        a_q, a_v, _ = pin.computeABADerivatives(arm.model, arm.data, q, dq, tau + wall)
        a_q, a_v = np.array(a_q), np.array(a_v)
        acc = np.array(pin.aba(arm.model, arm.data, q, dq, tau + wall))
        if contact:
            a_q = a_q - model.wall_stiffness * np.outer(self._kin.H_inv @ c, c)
        G = np.zeros((2 * n + 1, 2 * n + 1))
        G[:n, n : 2 * n] = np.eye(n)
        G[n : 2 * n, :n] = a_q
        G[n : 2 * n, n : 2 * n] = a_v
        G[n : 2 * n, 2 * n] = acc - a_v @ dq
        return G


class _Steps(dict[bool, np.ndarray]):
    """expm(G_k h) of one period, free and in contact, each computed on first look-up."""

    def __init__(self, generators: Mapping[bool, np.ndarray], h: float) -> None:
        super().__init__()
        self._generators, self._h = generators, h

    def __missing__(self, inside: bool) -> np.ndarray:
        step = self[inside] = expm(self._generators[inside] * self._h)
        return step


@dataclass(frozen=True)
class _Period:
    """One held period of the path model: G_k free and in contact, c = uᵀ J(θ_k) [m/rad],
    x_k [m], the substep h [s] and n; z = (δθ, θ̇, 1) as in the module docstring."""

    generators: Mapping[bool, np.ndarray]
    c: np.ndarray
    x_k: float
    h: float
    n: int

    def observe(self, z: np.ndarray) -> tuple[float, float]:
        """x [m] and ẋ [m/s] at z."""
        n = self.n
        return self.x_k + float(self.c @ z[:n]), float(self.c @ z[n : 2 * n])

    def advance(self, z: np.ndarray, inside: bool, sigma: float) -> np.ndarray:
        """z after σ [s], in contact (``inside``) or free: expm(G σ) z."""
        return expm(self.generators[inside] * sigma) @ z

    def find(self, z: np.ndarray, inside: bool, which: int) -> float:
        """σ ∈ (0, h] [s] where x (``which`` 0) or ẋ (1) crosses zero from z."""
        from scipy.optimize import brentq  # lazily, as in .sampled_simulation

        return brentq(
            lambda sigma: self.observe(self.advance(z, inside, sigma))[which],
            0.0,
            self.h,
            xtol=1e-16,
        )


def _simulate(
    model: PathImpactModel,
    dq0: np.ndarray | None,
    approach_speed: float,
    horizon: float,
    substeps: int,
    window: float | None = None,
) -> PathImpact:
    """:meth:`PathImpactModel.simulate` (one period at a time, see the module docstring)."""
    n = model.arm.n
    dq = model.net_approach(approach_speed) if dq0 is None else np.array(dq0, dtype=float)
    if dq.shape != (n,) or not np.all(np.isfinite(dq)):
        raise ValueError(f"dq0 must be {n} finite values")
    if substeps < 1 or not (math.isfinite(horizon) and horizon > 0.0):
        raise ValueError("substeps must be >= 1 and horizon > 0")
    T, h = model.period, model.period / substeps
    q = model.q0.copy()
    t, saturated = 0.0, 0
    events: ContactEvents | None = None
    first: LinearImpact | None = None
    if window is not None and not (math.isfinite(window) and window > 0.0):
        raise ValueError(f"window must be > 0 s, got {window!r}")
    periods = math.ceil(horizon / T) if window is None else round(window / T)
    for _ in range(periods):
        kin = model.arm.kinematics(q)
        tau, cut = model.held_command(q, dq, kin)
        saturated += cut
        period = _Period(*model.period_generators(q, dq, tau, kin), h, n)
        flows = (period.observe, period.advance, period.find)
        if events is None:
            events = ContactEvents(model.wall_stiffness, period.x_k, float(period.c @ dq))
        steps = _Steps(period.generators, h)
        z = np.zeros(2 * n + 1)
        z[n : 2 * n] = dq
        z[2 * n] = 1.0
        for _ in range(substeps):
            z, impact = events.substep(z, steps[events.contact] @ z, t, h, flows)
            if impact is not None:
                if window is None:
                    return PathImpact(impact, saturated)
                first = first or impact
                events.leave_wall()
            t += h
        q, dq = q + z[:n], z[n : 2 * n].copy()
    if events is None:  # not reached: horizon > 0 gives at least one period
        raise ValueError(f"horizon {horizon} s holds no control period")
    if first is None:
        return PathImpact(events.unseparated(horizon), saturated)
    peak = {"peak_penetration": events.peak, "time_of_peak": events.t_peak}
    peak["peak_force"] = model.wall_stiffness * events.peak
    return PathImpact(replace(first, **peak), saturated)
