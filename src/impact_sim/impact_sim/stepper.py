"""Fixed-step integration of the arm against the spring wall (the paper's ROBSIM, Section 5.2).

The equations of motion are eq. 21 of the paper with the wall force on the tip:

    H(θ) θ̈ + C(θ, θ̇) θ̇ + G(θ) = τ + Jᵀ(θ) F_wall,     F_wall = f(x, ẋ) n,

solved for θ̈ by Pinocchio's ``aba``. One publish period (1 ms) is integrated with classical RK4
in fixed substeps (0.1 ms by default), the torque τ held constant over the period (zero-order
hold). A divergence guard refuses a period that ends non-finite or deeper than
``max_penetration`` and keeps the last valid state. No ROS import here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from impact_dynamics import ArmModel, operational_inertia

from .contact import Wall

#: Relative tolerance when checking that the publish period is a whole number of substeps.
_PERIOD_TOLERANCE = 1e-9


class DivergenceError(RuntimeError):
    """Integration was stopped by the divergence guard; the message says why."""


@dataclass(frozen=True)
class ContactReading:
    """What a force sensor and the joint encoders of the real robot would show at one instant.

    Attributes:
        tip: tip position (x, y) [m].
        tip_velocity: tip velocity (x, y) [m/s].
        penetration: x [m], > 0 inside the wall.
        normal_velocity: ẋ [m/s], > 0 moving into the wall.
        normal_force: f ≥ 0 [N], the push along n.
        force: the wall's force on the tip f n (x, y) [N].
    """

    tip: tuple[float, float]
    tip_velocity: tuple[float, float]
    penetration: float
    normal_velocity: float
    normal_force: float
    force: tuple[float, float]

    @property
    def in_contact(self) -> bool:
        """True while the tip is inside the wall."""
        return self.penetration > 0.0


def substeps_per_period(period: float, substep: float) -> int:
    """Number of substeps of ``substep`` [s] in one publish ``period`` [s].

    Raises:
        ValueError: non-positive values, or ``period`` is not a whole multiple of ``substep``.
    """
    if not (math.isfinite(period) and period > 0 and math.isfinite(substep) and substep > 0):
        raise ValueError(f"period and substep must be > 0, got {period!r}, {substep!r}")
    count = round(period / substep)
    if count < 1 or abs(count * substep - period) > _PERIOD_TOLERANCE * period:
        raise ValueError(
            f"publish period {period} s must be a whole multiple of the substep {substep} s"
        )
    return count


class Stepper:
    """State and fixed-step RK4 integrator of the arm hitting the wall.

    Not thread-safe (it owns the arm's Pinocchio scratch data).

    Args:
        arm: the arm model (its gravity is the simulation's gravity).
        wall: the wall.
        period: publish period [s]; one :meth:`step` advances time by it.
        substep: RK4 step [s]; ``period`` must be a whole multiple of it.
        max_penetration: the divergence guard's depth limit [m].
    """

    def __init__(
        self,
        arm: ArmModel,
        wall: Wall,
        *,
        period: float = 1e-3,
        substep: float = 1e-4,
        max_penetration: float = 0.05,
    ) -> None:
        if arm.m != 2:
            raise ValueError("the wall lives in a plane: the arm needs two task axes")
        if not (math.isfinite(max_penetration) and max_penetration > 0):
            raise ValueError(f"max_penetration must be > 0, got {max_penetration!r}")
        self.arm = arm
        self.n_substeps = substeps_per_period(period, substep)
        self.period = period
        self.substep = period / self.n_substeps
        self.max_penetration = max_penetration
        self._model = arm.model
        self._data = arm.data
        self._frame = arm.tip_frame_id
        self._ax0, self._ax1 = arm.task_axes
        self.wall = wall
        self.q = np.zeros(arm.n)
        self.dq = np.zeros(arm.n)
        self.tau = np.zeros(arm.n)
        self.steps = 0
        self.diverged = False
        self.status = "ok"

    # --- state ----------------------------------------------------------------------------
    @property
    def wall(self) -> Wall:
        """The wall (assign a new :class:`Wall` to move it)."""
        return self._wall

    @wall.setter
    def wall(self, wall: Wall) -> None:
        self._wall = wall
        self._w0, self._w1 = wall.point
        self._n0, self._n1 = wall.normal
        self._uses_rate = wall.uses_rate

    @property
    def time(self) -> float:
        """Simulated time [s] (``steps`` periods since start)."""
        return self.steps * self.period

    def set_state(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Set θ [rad] and θ̇ [rad/s] and clear the divergence flag (time keeps running)."""
        q = np.array(q, dtype=float)
        dq = np.array(dq, dtype=float)
        if q.shape != (self.arm.n,) or dq.shape != (self.arm.n,):
            raise ValueError(f"q and dq need {self.arm.n} values each")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise ValueError("q and dq must be finite")
        self.q, self.dq = q, dq
        self.tau = np.zeros(self.arm.n)
        self.diverged = False
        self.status = "ok"

    # --- dynamics -------------------------------------------------------------------------
    def acceleration(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """θ̈ [rad/s²] of eq. 21 with the wall force, H θ̈ + C θ̇ + G = τ + Jᵀ f n."""
        model, data, frame = self._model, self._data, self._frame
        pin.forwardKinematics(model, data, q)
        p = pin.updateFramePlacement(model, data, frame).translation
        n0, n1 = self._n0, self._n1
        x = n0 * (self._w0 - p[self._ax0]) + n1 * (self._w1 - p[self._ax1])
        if x <= 0.0:
            return pin.aba(model, data, q, dq, tau)
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        Jn = n0 * J[self._ax0] + n1 * J[self._ax1]  # n·J: 1×n [m/rad]
        x_rate = -float(Jn @ dq) if self._uses_rate else 0.0
        f = self._wall.force(x, x_rate)
        return pin.aba(model, data, q, dq, tau + f * Jn)

    def _rk4(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h = self.substep
        h2 = 0.5 * h
        acc = self.acceleration
        a1 = acc(q, dq, tau)
        v2 = dq + h2 * a1
        a2 = acc(q + h2 * dq, v2, tau)
        v3 = dq + h2 * a2
        a3 = acc(q + h2 * v2, v3, tau)
        v4 = dq + h * a3
        a4 = acc(q + h * v3, v4, tau)
        h6 = h / 6.0
        return q + h6 * (dq + 2.0 * (v2 + v3) + v4), dq + h6 * (a1 + 2.0 * (a2 + a3) + a4)

    def step(self, tau: np.ndarray) -> None:
        """Advance one period with the torque τ [N m] held; time advances even when diverged.

        Raises:
            DivergenceError: the period ended non-finite or beyond ``max_penetration``; the
                state is left at the last valid one, :attr:`diverged` is set (raised once: later
                calls just advance time).
        """
        self.steps += 1
        if self.diverged:
            return
        tau = np.asarray(tau, dtype=float)
        q, dq = self.q, self.dq
        for _ in range(self.n_substeps):
            q, dq = self._rk4(q, dq, tau)
        reason = None
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            reason = "non-finite state"
        else:
            x = self._wall.penetration(self._tip(q))
            if x > self.max_penetration:
                reason = f"penetration {x:.6g} m beyond max_penetration {self.max_penetration} m"
        if reason is not None:
            self.diverged = True
            self.status = f"diverged at t = {self.time:.3f} s: {reason}; integration stopped"
            raise DivergenceError(self.status)
        self.q, self.dq, self.tau = q, dq, tau

    # --- measurements ---------------------------------------------------------------------
    def _tip(self, q: np.ndarray) -> tuple[float, float]:
        pin.forwardKinematics(self._model, self._data, q)
        p = pin.updateFramePlacement(self._model, self._data, self._frame).translation
        return float(p[self._ax0]), float(p[self._ax1])

    def reading(self) -> ContactReading:
        """Tip, penetration, its rate and the wall force at the current state."""
        J = pin.computeFrameJacobian(
            self._model, self._data, self.q, self._frame, pin.LOCAL_WORLD_ALIGNED
        )
        p = self._data.oMf[self._frame].translation
        tip = (float(p[self._ax0]), float(p[self._ax1]))
        v = (float(J[self._ax0] @ self.dq), float(J[self._ax1] @ self.dq))
        wall = self._wall
        x = wall.penetration(tip)
        x_rate = wall.penetration_rate(v)
        f = wall.force(x, x_rate)
        return ContactReading(
            tip=tip,
            tip_velocity=v,
            penetration=x,
            normal_velocity=x_rate,
            normal_force=f,
            force=(f * wall.normal[0], f * wall.normal[1]),
        )

    def energy(self) -> float:
        """Kinetic energy ½ θ̇ᵀHθ̇ plus the wall spring's ½ K_e x² [J] (zero gravity assumed)."""
        x = self._wall.penetration(self._tip(self.q))
        return self.arm.kinetic_energy(self.q, self.dq) + self._wall.potential_energy(x)


# --- reset ---------------------------------------------------------------------------------
def net_motion_velocity(arm: ArmModel, q: np.ndarray, speed: float, wall: Wall) -> np.ndarray:
    """θ̇ = J_H⁺ (v u) [rad/s]: tip speed v [m/s] along u = −n with net motion only (Sec. 5.2).

    Raises:
        SingularConfigurationError: J H⁻¹ Jᵀ is singular at q.
    """
    kin = arm.kinematics(q)
    op = operational_inertia(kin.J, kin.H_inv)
    u = -np.asarray(wall.normal)
    return op.J_H_pinv @ (speed * u)


def validate_reset(
    arm: ArmModel,
    wall: Wall,
    q: np.ndarray,
    dq: np.ndarray | None,
    approach_speed: float,
    *,
    contact_tolerance: float = 1e-9,
) -> tuple[np.ndarray, np.ndarray]:
    """Check a reset request and return (θ [rad], θ̇ [rad/s]).

    Args:
        q: joint angles [rad], inside the URDF limits.
        dq: joint rates [rad/s], or None to start with net motion only at ``approach_speed``.
        approach_speed: tip speed along −n [m/s], ≥ 0 (used when ``dq`` is None).
        contact_tolerance: penetration [m] still accepted as "touching".

    Raises:
        ValueError: non-finite or wrong-size values, joints outside limits, negative speed,
            the tip already inside the wall, or a singular configuration with an approach speed.
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (arm.n,):
        raise ValueError(f"position needs {arm.n} values, got {q.size}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"position must be finite, got {q.tolist()}")
    if not arm.within_limits(q):
        raise ValueError(
            f"position {q.tolist()} rad is outside the joint limits "
            f"[{arm.lower_limits.tolist()}, {arm.upper_limits.tolist()}]"
        )
    x = wall.penetration(arm.tip_position(q))
    if x > contact_tolerance:
        raise ValueError(f"the tip would start {x:.6g} m inside the wall")
    if dq is None:
        if not (math.isfinite(approach_speed) and approach_speed >= 0):
            raise ValueError(f"approach_speed must be finite and >= 0, got {approach_speed!r}")
        try:
            dq = net_motion_velocity(arm, q, approach_speed, wall)
        except ValueError as exc:  # SingularConfigurationError is a ValueError
            raise ValueError(f"cannot give the tip an approach velocity here: {exc}") from exc
    else:
        dq = np.asarray(dq, dtype=float)
        if dq.shape != (arm.n,):
            raise ValueError(f"velocity needs {arm.n} values (or none), got {dq.size}")
        if not np.all(np.isfinite(dq)):
            raise ValueError(f"velocity must be finite, got {dq.tolist()}")
    return q.copy(), np.array(dq, dtype=float)
