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
(:func:`..law.damping_nd.damping_cycle`, or :func:`..law.closed_form_2d.damping_cycle_2d` where
the controller uses it: :func:`..law.closed_form_2d.closed_form_law`) saturated net-first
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
the same function, so the model is piecewise linear in time.

The controller as it runs (:mod:`impact_dynamics.conditions`):

- **the gate**: at each sample the wall force K_e max(x_k, 0) goes through the controller's own
  :class:`..law.gate.ContactGate`; while it is closed (``on_contact`` before the first sample in
  contact, and after ``release_time`` out of contact) the damping is zero;
- **gravity**: an arm with gravity gets the controller's compensation G(θ_k) held over the
  period, whether the gate is open or not, the damping saturated within what the limits leave
  beside |G| (:func:`..law.held_command.held_command`, the controller's function); the wall
  and gravity both enter ``aba`` and its derivatives;
- **the onset's phase** φ: the contact begins at t = 0, the sample before it was at −φ T (it saw
  no wall), so the first held period lasts (1 − φ) T and the samples follow at (1 − φ) T + k T.
  Under ``always`` the first period's torque is the law at the onset's state (the approach's
  own damping before it is not modelled: the suite's impacts start at the wall).

Units: θ [rad], θ̇ [rad/s], τ [N m], x [m], times [s].
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import numpy as np
import pinocchio as pin

from ..conditions import ImpactConditions
from ..law.closed_form_2d import DampingCycle, closed_form_law, damping_cycle_2d
from ..law.damping_nd import damping_cycle
from ..law.gate import ContactGate
from ..law.held_command import closed_gate_command, held_command
from ..law.operational import operational_inertia, unit_direction
from ..model.arm import ArmModel, Kinematics
from .contact_events import ContactEvents, LinearImpact
from .held_period import HeldPeriod, PeriodGenerators, PeriodSteps
from .sampled_simulation import DEFAULT_HORIZON, DEFAULT_SUBSTEPS


@dataclass(frozen=True)
class PathImpact:
    """The path model's impact and how often its held torque was saturated.

    Attributes:
        impact: the :class:`LinearImpact` (times from the start of the simulation).
        saturated_periods: control periods whose command was saturated (net or null part cut).
        peak_joint_rates: the largest |θ̇_i| of each joint from the start to the end of the
            simulation (the approach and the impact, at every substep) [rad/s].
    """

    impact: LinearImpact
    saturated_periods: int
    peak_joint_rates: np.ndarray | None = None


@dataclass(frozen=True)
class PathImpactModel:
    """The impact of ``arm`` from θ₀ against a wall through its tip with normal −u, under the
    held law, linearised at every period (see the module docstring).

    Attributes:
        arm: the arm (its gravity, compensated by the controller); its Pinocchio ``data`` is
            used as scratch.
        q0: the contact configuration θ₀ [rad] (the tip on the wall).
        u: unit impact direction (= −n, into the wall), m values.
        conditions: the impact's conditions (:class:`~impact_dynamics.conditions.
            ImpactConditions`): K_D (given), h1, h2, K_e [N/m] (ideal spring wall), the control
            period T > 0 [s], the torque limits, the gate (activation, its force threshold
            [N] and release time [s]) and the onset's phase φ; their gravity is the arm's.
    """

    arm: ArmModel
    q0: np.ndarray
    u: np.ndarray
    conditions: ImpactConditions

    @classmethod
    def for_conditions(
        cls, arm: ArmModel, q0: np.ndarray, u: Sequence[float], conditions: ImpactConditions
    ) -> PathImpactModel:
        """The model of ``arm`` at θ₀ for an impact's conditions (they must give K_D, and their
        gravity must be the arm model's; the record checked its own values).

        Raises:
            ValueError: q0 not n finite values; K_D or the torque limits not n values; K_D
                missing; gravity other than the arm's; a continuous law (control period 0).
        """
        n = arm.n
        q = np.array(q0, dtype=float)
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q0 must be {n} finite values")
        if conditions.kd is None or len(conditions.kd) != n:
            raise ValueError(f"the conditions must give K_D (kd), {n} values, for the path model")
        limits = conditions.torque_limit
        if limits is not None and len(limits) != n:
            raise ValueError(f"torque_limit must be {n} values, got {list(limits)}")
        if conditions.control_period <= 0.0:
            raise ValueError("the path model is of the held law: control_period must be > 0")
        if not np.array_equal(arm.model.gravity.linear, conditions.gravity):
            raise ValueError(
                f"the conditions' gravity {list(conditions.gravity)} is not the arm model's "
                f"{arm.model.gravity.linear.tolist()}: load the arm with the same gravity"
            )
        return cls(arm, q, unit_direction(np.asarray(u, dtype=float), arm.m), conditions)

    @classmethod
    def create(
        cls,
        arm: ArmModel,
        q0: np.ndarray,
        u: Sequence[float],
        kd: Sequence[float],
        *,
        period: float,
        **conditions: Any,
    ) -> PathImpactModel:
        """The model for K_D ``kd`` [N m s/rad], the control ``period`` [s] and the other
        fields of :class:`~impact_dynamics.conditions.ImpactConditions` by name (h1, h2,
        wall_stiffness, torque_limit, activation, …; the rest the record's defaults, which
        are the controller's), the arm's gravity.

        Raises:
            ValueError: a value the record or :meth:`for_conditions` refuses.
        """
        gravity = tuple(float(g) for g in arm.model.gravity.linear)
        values = {"kd": kd, "control_period": period, "gravity": gravity, **conditions}
        return cls.for_conditions(arm, q0, u, ImpactConditions().with_values(**values))

    def net_approach(self, speed: float) -> np.ndarray:
        """θ̇ = J_H⁺ (v u) [rad/s] at θ₀: tip speed v [m/s] along u, net motion only."""
        kin = self.arm.kinematics(self.q0)
        return operational_inertia(kin.J, kin.H_inv).J_H_pinv @ (float(speed) * self.u)

    # --- one period ----------------------------------------------------------------------
    def held_command(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        kin: Kinematics | None = None,
        active: bool = True,
    ) -> tuple[np.ndarray, bool]:
        """The controller's command at (θ, θ̇): eqs. 16–20 saturated net-first with the
        gravity compensation G(θ) (the gate open), or G(θ) alone (closed), and whether the
        damping was saturated (no limit: never). ``kin``: ``arm.kinematics(q)``, when the
        caller has it."""
        gravity, c = self._gravity_torque(q), self.conditions
        if not active:
            return np.asarray(closed_gate_command(self.arm.n, c.torque_limit, gravity)), False
        kin = self.arm.kinematics(q) if kin is None else kin
        sat, command = held_command(*self._cycle(kin, dq)[:2], c.torque_limit, gravity)
        return np.asarray(command), sat is not None and sat.saturated

    def _cycle(self, kin: Kinematics, dq: np.ndarray) -> DampingCycle:
        """Eqs. 16–20 at (θ, θ̇) as the controller computes them: the float closed form for a
        2-D task without gravity, numpy otherwise (:func:`..law.closed_form_2d.closed_form_law`,
        the controller's rule)."""
        c, u = self.conditions, self.u
        if closed_form_law(self.arm.m, self._has_gravity):
            J, H_inv, axis = kin.J.tolist(), kin.H_inv.tolist(), (float(u[0]), float(u[1]))
            return damping_cycle_2d(J, H_inv, c.kd, dq.tolist(), c.h1, c.h2, axis)
        return damping_cycle(kin.J, kin.H_inv, np.asarray(c.kd), dq, c.h1, c.h2, u)

    def _gravity_torque(self, q: np.ndarray) -> list[float] | None:
        """G(θ) [N m] of the arm's gravity, None without gravity."""
        if not self._has_gravity:
            return None
        return pin.computeGeneralizedGravity(self.arm.model, self.arm.data, q).tolist()

    @cached_property
    def _has_gravity(self) -> bool:
        return bool(np.any(np.asarray(self.arm.model.gravity.linear) != 0.0))

    def gate(self) -> ContactGate:
        """A new gate of this model's controller (free motion)."""
        c = self.conditions
        return ContactGate(c.activation, c.contact_force_threshold, c.release_time)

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
        return PeriodGenerators(self, q, dq, tau, kin, c, x_k), c, x_k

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
    T, phase = model.conditions.control_period, model.conditions.contact_phase
    stiffness = model.conditions.wall_stiffness
    q = model.q0.copy()
    t, saturated = 0.0, 0
    events: ContactEvents | None = None
    first: LinearImpact | None = None
    if window is not None and not (math.isfinite(window) and window > 0.0):
        raise ValueError(f"window must be > 0 s, got {window!r}")
    periods = math.ceil(horizon / T) if window is None else round(window / T)
    rates = np.abs(dq)  # the largest joint rates seen, from the approach's on
    gate = model.gate()
    # the sample before the onset, φ T earlier, saw no wall (the gate's state for period 0)
    active = gate.update(False, -phase * T)
    for k in range(periods):
        kin = model.arm.kinematics(q)
        if k == 0:
            length = (1.0 - phase) * T
        else:  # a sample: the wall force of this instant through the controller's gate
            length = T
            x_now = float(model.u @ (kin.tip - model._tip0))
            active = gate.update(gate.in_contact(stiffness * max(x_now, 0.0)), t)
        h = length / substeps
        tau, cut = model.held_command(q, dq, kin, active)
        saturated += cut
        period = HeldPeriod(*model.period_generators(q, dq, tau, kin), h, n)
        flows = (period.observe, period.advance, period.find)
        if events is None:
            events = ContactEvents(stiffness, period.x_k, float(period.c @ dq))
        steps = PeriodSteps(period.generators, h)
        z = np.zeros(2 * n + 1)
        z[n : 2 * n] = dq
        z[2 * n] = 1.0
        for _ in range(substeps):
            z, impact = events.substep(z, steps[events.contact] @ z, t, h, flows)
            np.maximum(rates, np.abs(z[n : 2 * n]), out=rates)
            if impact is not None:
                if window is None:
                    return PathImpact(impact, saturated, rates)
                first = first or impact
                events.leave_wall()
            t += h
        q, dq = q + z[:n], z[n : 2 * n].copy()
    if events is None:  # not reached: horizon > 0 gives at least one period
        raise ValueError(f"horizon {horizon} s holds no control period")
    if first is None:
        return PathImpact(events.unseparated(horizon), saturated, rates)
    peak = {"peak_penetration": events.peak, "time_of_peak": events.t_peak}
    peak["peak_force"] = stiffness * events.peak
    return PathImpact(replace(first, **peak), saturated, rates)
