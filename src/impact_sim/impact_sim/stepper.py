"""Fixed-step integration of the arm against the spring wall (the paper's ROBSIM, Section 5.2).

The equations of motion are eq. 21 of the paper with the wall force on the tip:

    H(θ) θ̈ + C(θ, θ̇) θ̇ + G(θ) = τ + Jᵀ(θ) F_wall,     F_wall = f(x, ẋ) n,

solved for θ̈ by Pinocchio's ``aba``. One publish period (1 ms) is integrated with classical RK4
in fixed substeps (0.1 ms by default), the torque τ held constant over the period (zero-order
hold). A divergence guard refuses a period that ends non-finite or deeper than
``max_penetration`` and keeps the last valid state. No ROS import here.

Besides the state at the end of each period, a step records x and ẋ at every substep, from
which :mod:`impact_sim.step_peak` finds the largest penetration and force *within* the step.

Two implementations of the same RK4 period: for a planar 3R chain (the paper's arm) the stage
arithmetic runs on Python floats, the tip and nᵀJ come from the closed form of
:class:`impact_dynamics.model.planar_chain.PlanarChain` (chosen by d = 2 and n = 3 and the chain's
geometry, :func:`~impact_dynamics.model.planar_chain.planar_3r`), and only
``aba`` goes through Pinocchio, with reused argument arrays; on vectors of three, every numpy
operation costs more than its arithmetic (bench/README.md, "Why the simulator's RK4 runs on
floats"). Any other arm uses the numpy version (:meth:`Stepper.acceleration` with RK4 on
arrays), which is also the reference the tests compare the float version with. A spatial arm
(three task axes, e.g. the Panda) meets a plane wall of any point and normal in 3-D; gravity
(the arm model's) enters ``aba`` and :meth:`Stepper.energy`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from impact_dynamics import ArmModel
from impact_dynamics.model.planar_chain import PlanarChain, planar_3r

from .contact import Wall
from .step_peak import StepPeak, peak_of_samples

#: Relative tolerance when checking that the publish period is a whole number of substeps.
_PERIOD_TOLERANCE = 1e-9


class DivergenceError(RuntimeError):
    """Integration was stopped by the divergence guard; the message says why."""


@dataclass(frozen=True)
class ContactReading:
    """What a force sensor and the joint encoders of the real robot would show at one instant.

    Attributes:
        tip: tip position in the task axes, (x, y) or (x, y, z) [m].
        tip_velocity: tip velocity in the task axes [m/s].
        penetration: x [m], > 0 inside the wall.
        normal_velocity: ẋ [m/s], > 0 moving into the wall.
        normal_force: f ≥ 0 [N], the push along n.
        force: the wall's force on the tip f n in the task axes [N].
    """

    tip: tuple[float, ...]
    tip_velocity: tuple[float, ...]
    penetration: float
    normal_velocity: float
    normal_force: float
    force: tuple[float, ...]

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
        closed_form: integrate on floats with the closed-form tip when the arm is a planar 3R
            chain (False: always the numpy version, e.g. to compare the two).
    """

    def __init__(
        self,
        arm: ArmModel,
        wall: Wall,
        *,
        period: float = 1e-3,
        substep: float = 1e-4,
        max_penetration: float = 0.05,
        closed_form: bool = True,
    ) -> None:
        if arm.m not in (2, 3):
            raise ValueError("the arm needs two (planar) or three (spatial) task axes")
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
        self._axes = list(arm.task_axes)
        self._ax0, self._ax1 = arm.task_axes[:2]
        self._rows = list(arm.task_axes)  # the task rows of positions and Jacobians
        self._gravity = bool(np.any(np.asarray(arm.model.gravity.linear) != 0.0))
        # d = 2, n = 3: the float version
        self._planar: PlanarChain | None = planar_3r(arm) if closed_form else None
        # argument arrays of aba, refilled in place by the float version
        self._q_arg = np.zeros(arm.n)
        self._dq_arg = np.zeros(arm.n)
        self._tau_arg = np.zeros(arm.n)
        self.wall = wall
        self.q = np.zeros(arm.n)
        self.dq = np.zeros(arm.n)
        self.tau = np.zeros(arm.n)
        self.steps = 0
        self.diverged = False
        self.status = "ok"
        self._peak: StepPeak | None = None
        self._samples: tuple[list[float], list[float]] = ([], [])

    @property
    def uses_closed_form(self) -> bool:
        """True when periods are integrated by the float version (planar 3R chain)."""
        return self._planar is not None

    # --- state ----------------------------------------------------------------------------
    @property
    def wall(self) -> Wall:
        """The wall (assign a new :class:`Wall` to move it)."""
        return self._wall

    @wall.setter
    def wall(self, wall: Wall) -> None:
        if len(wall.normal) != self.arm.m:
            raise ValueError(f"a {len(wall.normal)}-D wall for an arm with {self.arm.m} task axes")
        self._wall = wall
        self._w0, self._w1 = wall.point[:2]
        self._n0, self._n1 = wall.normal[:2]
        self._wall_point = np.asarray(wall.point)
        self._wall_normal = np.asarray(wall.normal)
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
        self._peak = None

    def reset(self, q: np.ndarray, dq: np.ndarray) -> None:
        """:meth:`set_state`, as a step of its own: the clock advances one period without
        integrating, so the reset state gets a stamp that names no other state."""
        self.set_state(q, dq)
        self.steps += 1

    # --- dynamics -------------------------------------------------------------------------
    def acceleration(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """θ̈ [rad/s²] of eq. 21 with the wall force, H θ̈ + C θ̇ + G = τ + Jᵀ f n."""
        model, data, frame = self._model, self._data, self._frame
        pin.forwardKinematics(model, data, q)
        p = pin.updateFramePlacement(model, data, frame).translation
        normal, rows = self._wall_normal, self._rows  # a line of the plane, or a plane in space
        x = float(normal @ (self._wall_point - p[rows]))
        if x <= 0.0:
            return pin.aba(model, data, q, dq, tau)
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        Jn = normal @ J[rows]  # n·J: 1×n [m/rad]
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

    def _period_floats(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One period of RK4 substeps on floats (planar 3R), the same stages as :meth:`_rk4`."""
        model, data, aba = self._model, self._data, pin.aba
        q_arg, dq_arg, tau_arg = self._q_arg, self._dq_arg, self._tau_arg
        planar = self._planar
        tip, tip_and_jn = planar.tip_3r, planar.tip_and_projected_jacobian_3r
        w0, w1, n0, n1 = self._w0, self._w1, self._n0, self._n1
        wall_force, uses_rate = self._wall.force, self._uses_rate
        t0, t1, t2 = tau.tolist()

        def acc(q0: float, q1: float, q2: float, v0: float, v1: float, v2: float) -> list[float]:
            q_arg[0] = q0
            q_arg[1] = q1
            q_arg[2] = q2
            dq_arg[0] = v0
            dq_arg[1] = v1
            dq_arg[2] = v2
            px, py = tip(q0, q1, q2)
            x = n0 * (w0 - px) + n1 * (w1 - py)
            if x <= 0.0:
                return aba(model, data, q_arg, dq_arg, tau).tolist()
            _, _, j0, j1, j2 = tip_and_jn(q0, q1, q2, n0, n1)  # nᵀJ [m/rad]
            f = wall_force(x, -(j0 * v0 + j1 * v1 + j2 * v2) if uses_rate else 0.0)
            tau_arg[0] = t0 + f * j0  # τ + Jᵀ f n
            tau_arg[1] = t1 + f * j1
            tau_arg[2] = t2 + f * j2
            return aba(model, data, q_arg, dq_arg, tau_arg).tolist()

        h = self.substep
        h2 = 0.5 * h
        h6 = h / 6.0
        q0, q1, q2 = self.q.tolist()
        d0, d1, d2 = self.dq.tolist()
        # x and ẋ at the start and after every substep, for the peak within the step
        px, py, j0, j1, j2 = tip_and_jn(q0, q1, q2, n0, n1)
        xs = [n0 * (w0 - px) + n1 * (w1 - py)]
        vs = [-(j0 * d0 + j1 * d1 + j2 * d2)]
        for _ in range(self.n_substeps):
            a10, a11, a12 = acc(q0, q1, q2, d0, d1, d2)
            v20, v21, v22 = d0 + h2 * a10, d1 + h2 * a11, d2 + h2 * a12
            a20, a21, a22 = acc(q0 + h2 * d0, q1 + h2 * d1, q2 + h2 * d2, v20, v21, v22)
            v30, v31, v32 = d0 + h2 * a20, d1 + h2 * a21, d2 + h2 * a22
            a30, a31, a32 = acc(q0 + h2 * v20, q1 + h2 * v21, q2 + h2 * v22, v30, v31, v32)
            v40, v41, v42 = d0 + h * a30, d1 + h * a31, d2 + h * a32
            a40, a41, a42 = acc(q0 + h * v30, q1 + h * v31, q2 + h * v32, v40, v41, v42)
            q0 += h6 * (d0 + 2.0 * (v20 + v30) + v40)
            q1 += h6 * (d1 + 2.0 * (v21 + v31) + v41)
            q2 += h6 * (d2 + 2.0 * (v22 + v32) + v42)
            d0 += h6 * (a10 + 2.0 * (a20 + a30) + a40)
            d1 += h6 * (a11 + 2.0 * (a21 + a31) + a41)
            d2 += h6 * (a12 + 2.0 * (a22 + a32) + a42)
            px, py, j0, j1, j2 = tip_and_jn(q0, q1, q2, n0, n1)
            xs.append(n0 * (w0 - px) + n1 * (w1 - py))
            vs.append(-(j0 * d0 + j1 * d1 + j2 * d2))
        self._samples = (xs, vs)
        return np.array((q0, q1, q2)), np.array((d0, d1, d2))

    def _penetration_and_rate(self, q: np.ndarray, dq: np.ndarray) -> tuple[float, float]:
        """x [m] and ẋ [m/s] at θ, θ̇ (Pinocchio; the numpy version's read-out)."""
        J = pin.computeFrameJacobian(
            self._model, self._data, q, self._frame, pin.LOCAL_WORLD_ALIGNED
        )
        p = self._data.oMf[self._frame].translation
        normal, rows = self._wall_normal, self._rows
        return float(normal @ (self._wall_point - p[rows])), -float((normal @ J[rows]) @ dq)

    def step_peak(self) -> StepPeak:
        """The largest penetration and force within the last step (at the current state and
        time when no step was integrated since :meth:`set_state`, or the last one diverged)."""
        if self._peak is not None:
            return self._peak
        x, rate = self._penetration_and_rate(self.q, self.dq)
        force = self._wall.force(x, rate)
        return StepPeak(x, self.time, force, self.time)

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
        tau = np.array(tau, dtype=float)  # a copy: the caller may reuse its array
        self._peak = None
        if self._planar is not None:
            q, dq = self._period_floats(tau)
            xs, vs = self._samples
        else:
            q, dq = self.q, self.dq
            x, rate = self._penetration_and_rate(q, dq)
            xs, vs = [x], [rate]
            for _ in range(self.n_substeps):
                q, dq = self._rk4(q, dq, tau)
                x, rate = self._penetration_and_rate(q, dq)
                xs.append(x)
                vs.append(rate)
        reason = None
        if not all(math.isfinite(v) for v in (*q.tolist(), *dq.tolist())):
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
        self._peak = peak_of_samples(
            xs, vs, self.time - self.period, self.substep, self._wall, self._uses_rate
        )

    # --- measurements ---------------------------------------------------------------------
    def _tip(self, q: np.ndarray) -> tuple[float, ...]:
        pin.forwardKinematics(self._model, self._data, q)
        p = pin.updateFramePlacement(self._model, self._data, self._frame).translation
        return tuple(float(p[a]) for a in self._rows)

    def reading(self) -> ContactReading:
        """Tip, penetration, its rate and the wall force at the current state."""
        J = pin.computeFrameJacobian(
            self._model, self._data, self.q, self._frame, pin.LOCAL_WORLD_ALIGNED
        )
        p = self._data.oMf[self._frame].translation
        tip = tuple(float(p[a]) for a in self._rows)
        v = tuple(float(J[a] @ self.dq) for a in self._rows)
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
            force=tuple(f * c for c in wall.normal),
        )

    def energy(self) -> float:
        """Kinetic energy ½ θ̇ᵀHθ̇ plus the wall spring's ½ K_e x² [J], plus the potential
        energy of gravity when the arm model has gravity."""
        x = self._wall.penetration(self._tip(self.q))
        energy = self.arm.kinetic_energy(self.q, self.dq) + self._wall.potential_energy(x)
        if self._gravity:
            energy += float(pin.computePotentialEnergy(self._model, self._data, self.q))
        return energy
