"""The impact control law of the paper's Section 3 as a pure object (no rclpy).

One call of :meth:`ImpactControlLaw.compute` is one 1 kHz control cycle:

1. H⁻¹(θ) from Pinocchio's ``computeMinverse`` and the tip Jacobian J(θ) from
   ``computeFrameJacobian`` (H itself is never needed: every quantity uses H⁻¹);
2. τ_D = −K_D θ̇ (eq. 16), split into net and null parts with J_H⁺ (eq. 17) and scaled by h1, h2
   (eqs. 18–20), with a damped pseudoinverse near a singularity
   (:func:`impact_dynamics.law.closed_form_2d.damping_cycle_2d`);
3. saturation that scales the null part down before the net part
   (:func:`impact_dynamics.law.saturation.saturate_net_first`);
4. diagnostics: a_x and the effective masses along the impact direction u = −n.

A spatial arm (three task axes, e.g. the Panda) takes the same law with the 3-D position
Jacobian of the tip and a 3-D normal (:func:`impact_dynamics.law.damping_nd.damping_cycle`); a
planar arm keeps the closed form on two axes. When the arm model has gravity, the command also
carries the gravity torque G(θ) (compensation); the damping torque is then saturated within
what the limits leave beside |G| (:func:`impact_dynamics.law.held_command.held_command`, the
function the sampled models predict it with).

:class:`impact_dynamics.law.gate.ContactGate` decides when the damping is applied
(``activation`` = ``on_contact`` or ``always``); while it is closed the controller sends
``tau_closed``, the gravity compensation alone (zero without gravity), never nothing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from impact_dynamics import ArmModel, paper
from impact_dynamics.conditions import ACTIVATIONS
from impact_dynamics.law.closed_form_2d import DampingCycle, closed_form_law, damping_cycle_2d
from impact_dynamics.law.damping_nd import damping_cycle
from impact_dynamics.law.gate import ContactGate
from impact_dynamics.law.held_command import closed_gate_command, held_command
from impact_dynamics.law.operational import SINGULAR_CONDITION
from impact_dynamics.law.saturation import SaturatedTorque, saturate_net_first
from impact_dynamics.model.arm import mirror_upper

__all__ = ["ACTIVATIONS", "ContactGate", "ControlOutput", "ImpactControlLaw", "check_gains"]

#: The wall normal assumed before any contact was seen: a wall facing −x (paper Figure 3).
DEFAULT_NORMAL: tuple[float, float] = paper.WALL_NORMAL


class ControlOutput(NamedTuple):
    """One control cycle's result (a named tuple: cheap to build at 1 kHz).

    Attributes:
        tau_net: applied net damping torque α h1 τ_Dp [N m].
        tau_null: applied null damping torque β h2 τ_Dh [N m].
        tau_command: tau_net + tau_null (+ G(θ)), within the torque limits [N m]: the
            command while the gate is open.
        saturation: the full saturation result (scales, clamped joints).
        normal: wall normal n used for the indices (unit, task axes).
        a_x: effective damping along u = −n, h1 included [1/s] (eq. 35).
        effective_mass: 1/(uᵀ M⁻¹ u) [kg], the mass a frictionless wall feels.
        effective_mass_locked: uᵀ M u [kg] (eq. 15).
        condition: cond(J H⁻¹ Jᵀ).
        damped: a damped pseudoinverse was used (near a singularity).
        compute_time: wall time of this cycle's computation [s].
        tau_closed: the command while the gate is closed: G(θ) within the limits (zeros
            without gravity) [N m].
    """

    tau_net: tuple[float, ...]
    tau_null: tuple[float, ...]
    tau_command: tuple[float, ...]
    saturation: SaturatedTorque
    normal: tuple[float, ...]
    a_x: float
    effective_mass: float
    effective_mass_locked: float
    condition: float
    damped: bool
    compute_time: float
    tau_closed: tuple[float, ...]

    def command(self, active: bool) -> tuple[float, ...]:
        """The torque sent for the gate's state: ``tau_command`` open, ``tau_closed`` closed."""
        return self.tau_command if active else self.tau_closed


def check_gains(
    n: int,
    *,
    kd: Sequence[float] | None = None,
    h1: float | None = None,
    h2: float | None = None,
    torque_limit: Sequence[float] | None = None,
) -> str | None:
    """The reason the given gains are invalid for an n-joint arm, or None when they are valid.

    kd: n finite values > 0 [N m s/rad]; h1, h2: finite ≥ 0; torque_limit: n finite values > 0
    [N m]. Arguments left None are not checked.
    """
    for name, values in (("kd", kd), ("torque_limit", torque_limit)):
        if values is None:
            continue
        values = list(values)
        if len(values) != n:
            return f"{name} must have {n} values, got {len(values)}"
        if not all(math.isfinite(float(v)) and float(v) > 0.0 for v in values):
            return f"{name} must be finite and > 0, got {values}"
    for name, value in (("h1", h1), ("h2", h2)):
        if value is None:
            continue
        if not (math.isfinite(float(value)) and float(value) >= 0.0):
            return f"{name} must be finite and >= 0, got {value!r}"
    return None


class ImpactControlLaw:
    """Net/null-scaled joint damping with net-first saturation (eqs. 16–20).

    Not thread-safe (it owns the arm's Pinocchio scratch data). The arm's task is 2-D (a planar
    arm, the closed form) or 3-D (a spatial arm).

    Args:
        arm: the arm model; its ``data`` is used as scratch.
        kd: diagonal of K_D [N m s/rad] (paper: 200, 150, 100).
        h1, h2: net and null scales.
        torque_limit: per-joint limits [N m].
        max_condition: cond(J H⁻¹ Jᵀ) above which the damped pseudoinverse is used.

    Raises:
        ValueError: invalid gains or an arm whose task is neither 2-D nor 3-D.
    """

    def __init__(
        self,
        arm: ArmModel,
        *,
        kd: Sequence[float] = paper.KD,
        h1: float = 1.0,
        h2: float = 1.0,
        torque_limit: Sequence[float] | None = None,
        max_condition: float = SINGULAR_CONDITION,
    ) -> None:
        if arm.m not in (2, 3):
            raise ValueError(f"the law needs a 2-D or 3-D task, the arm has {arm.m} axes")
        self.arm = arm
        self.gravity_compensation = bool(np.any(np.asarray(arm.model.gravity.linear) != 0.0))
        # the float closed form where the maths allows it (a 2-D task, no gravity torque)
        self._closed_form = closed_form_law(arm.m, self.gravity_compensation)
        self.n = arm.n
        self._zero = (0.0,) * arm.n
        self.max_condition = float(max_condition)
        self._model = arm.model
        self._data = arm.data
        self._frame = arm.tip_frame_id
        self._rows = arm.task_axes
        self._row_index = list(arm.task_axes)  # for numpy row selection, built once
        limits = arm.effort_limits if torque_limit is None else torque_limit
        self.kd: tuple[float, ...] = ()
        self.h1 = self.h2 = 0.0
        self.torque_limit: tuple[float, ...] = ()
        self.set_gains(kd=kd, h1=h1, h2=h2, torque_limit=limits)

    def set_gains(
        self,
        *,
        kd: Sequence[float] | None = None,
        h1: float | None = None,
        h2: float | None = None,
        torque_limit: Sequence[float] | None = None,
    ) -> None:
        """Change some gains at once; on any invalid value nothing changes.

        Raises:
            ValueError: with the reason (see :func:`check_gains`).
        """
        reason = check_gains(self.n, kd=kd, h1=h1, h2=h2, torque_limit=torque_limit)
        if reason:
            raise ValueError(reason)
        if kd is not None:
            self.kd = tuple(float(v) for v in kd)
        if h1 is not None:
            self.h1 = float(h1)
        if h2 is not None:
            self.h2 = float(h2)
        if torque_limit is not None:
            self.torque_limit = tuple(float(v) for v in torque_limit)

    def compute(
        self,
        q: np.ndarray,
        dq: Sequence[float],
        normal: tuple[float, ...] = DEFAULT_NORMAL,
    ) -> ControlOutput:
        """One control cycle at θ = ``q`` [rad], θ̇ = ``dq`` [rad/s].

        Args:
            q: joint angles, float64 array of n values [rad] (finite: the caller checks).
            dq: joint rates, n values [rad/s] (finite).
            normal: the wall's outward unit normal n in the task axes; the indices use u = −n.

        Returns:
            the saturated command and diagnostics; never NaN for finite inputs.
        """
        start = time.perf_counter()
        if not self._closed_form:
            cycle, sat, command, closed = self._cycle_nd(q, dq, normal)
            normal = tuple(normal)
        else:
            model, data = self._model, self._data
            H_inv = pin.computeMinverse(model, data, q).tolist()
            J6 = pin.computeFrameJacobian(model, data, q, self._frame, pin.LOCAL_WORLD_ALIGNED)
            r0, r1 = self._rows
            cycle = damping_cycle_2d(
                (J6[r0].tolist(), J6[r1].tolist()),
                H_inv,
                self.kd,
                dq,
                self.h1,
                self.h2,
                (-normal[0], -normal[1]),
                max_condition=self.max_condition,
            )
            sat = saturate_net_first(cycle.net, cycle.null, self.torque_limit)
            command = sat.command
            closed = self._zero
        return ControlOutput(
            sat.net,
            sat.null,
            command,
            sat,
            normal,
            cycle.a_x,
            cycle.effective_mass,
            cycle.effective_mass_locked,
            cycle.condition,
            cycle.damped,
            time.perf_counter() - start,
            closed,
        )

    def _cycle_nd(
        self, q: np.ndarray, dq: Sequence[float], normal: tuple[float, ...]
    ) -> tuple[DampingCycle, SaturatedTorque, tuple[float, ...], tuple[float, ...]]:
        """The cycle in numpy for any task (a spatial arm, or with gravity compensation): the
        damping cycle, its saturation, the open gate's command (gravity torque G(θ) included)
        and the closed gate's (G(θ) alone)."""
        model, data = self._model, self._data
        H_inv = mirror_upper(pin.computeMinverse(model, data, q))  # upper triangle filled
        J6 = pin.computeFrameJacobian(model, data, q, self._frame, pin.LOCAL_WORLD_ALIGNED)
        cycle = damping_cycle(
            J6[self._row_index],
            H_inv,
            np.asarray(self.kd),
            np.asarray(dq, dtype=float),
            self.h1,
            self.h2,
            -np.asarray(normal, dtype=float),
            max_condition=self.max_condition,
        )
        gravity = (
            pin.computeGeneralizedGravity(model, data, q).tolist()
            if self.gravity_compensation
            else None
        )
        sat, command = held_command(cycle.net, cycle.null, self.torque_limit, gravity)
        return cycle, sat, command, closed_gate_command(self.n, self.torque_limit, gravity)
