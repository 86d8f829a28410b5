"""A serial arm loaded from URDF with Pinocchio, seen through the position of one tip frame.

The paper's quantities (Section 2) need, for a configuration θ [rad] and joint rates θ̇ [rad/s]:
the joint-space inertia H(θ) [kg m²], the Coriolis/centrifugal torque C(θ, θ̇)θ̇ [N m], the tip
position p(θ) [m], the m×n tip position Jacobian J(θ) [m/rad] and its time derivative J̇ [m/(rad s)].
The task dimension m is chosen by ``task_axes``: rows of the world-aligned linear Jacobian (the
paper's planar arm uses x and y, m = 2, n = 3).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

DEFAULT_TIP_FRAME = "tip"
#: Joint speed limit [rad/s] for joints whose URDF gives no velocity limit.
DEFAULT_MAX_JOINT_SPEED = 50.0
PLANAR_AXES: tuple[int, ...] = (0, 1)


def mirror_upper(matrix: np.ndarray) -> np.ndarray:
    """``matrix`` (n×n, float) made symmetric in place from its upper triangle (what
    Pinocchio's ``crba`` and ``computeMinverse`` fill) and returned: bit for bit what
    ``triu(A) + triu(A, 1).T`` gives, in one fancy-index store (2.5 against 14 µs, n = 3).
    Pass a copy where the array is Pinocchio's own ``data`` (the controller's 1 kHz cycle
    mirrors its scratch result without one)."""
    lower = _lower_indices(matrix.shape[0])
    matrix[lower] = matrix.T[lower]
    return matrix


def symmetric_from_upper(upper: np.ndarray) -> np.ndarray:
    """A new symmetric matrix from the upper triangle of ``upper`` (:func:`mirror_upper` of a
    copy)."""
    return mirror_upper(np.array(upper, dtype=float))


_LOWER: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _lower_indices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The strictly lower triangle's indices of an n×n matrix, made once per n."""
    if n not in _LOWER:
        _LOWER[n] = np.tril_indices(n, -1)
    return _LOWER[n]


def default_urdf_path() -> Path:
    """Return the path of the paper's arm (Table 1) as installed or in the source tree.

    Looks, in order, at ``$IMPACT_ARM_URDF``, the ``impact_dynamics`` share folder of every
    prefix on ``AMENT_PREFIX_PATH``, and the repository's ``config/arm.urdf``.

    Raises:
        FileNotFoundError: when no copy is found.
    """
    override = os.environ.get("IMPACT_ARM_URDF")
    return config_path("arm.urdf", [Path(override)] if override else [])


def config_path(name: str, first: Sequence[Path] = ()) -> Path:
    """Return the path of the configuration file ``name`` (a URDF of ``config/``).

    Looks, in order, at ``first``, the ``impact_dynamics`` share folder of every prefix on
    ``AMENT_PREFIX_PATH``, and the repository's ``config/`` folder.

    Raises:
        FileNotFoundError: when no copy is found.
    """
    candidates = list(first)
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        candidates.append(Path(prefix, "share", "impact_dynamics", "config", name))
    here = Path(__file__).resolve()
    candidates.extend(parent / "config" / name for parent in here.parents)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    hint = " (set IMPACT_ARM_URDF or build the workspace)" if name == "arm.urdf" else ""
    raise FileNotFoundError(f"{name} not found{hint}")


@dataclass(frozen=True)
class Kinematics:
    """Configuration-dependent matrices at one θ.

    Attributes:
        H: joint-space inertia matrix, n×n [kg m²] (eq. 1).
        H_inv: its inverse, from Pinocchio's ``computeMinverse`` [1/(kg m²)].
        J: tip position Jacobian, m×n [m/rad] (eq. 3).
        tip: tip position, m-vector [m].
    """

    H: np.ndarray
    H_inv: np.ndarray
    J: np.ndarray
    tip: np.ndarray


class ArmModel:
    """Immutable Pinocchio model of a serial arm with scratch data for the tip frame.

    Not thread-safe: one instance per thread (Pinocchio's ``data`` is scratch memory).

    Args:
        urdf_path: URDF file; the paper's arm when None.
        tip_frame: name of the frame whose position is the task variable.
        task_axes: world axes (0 = x, 1 = y, 2 = z) that form the task space.
        gravity: gravity vector in world [m/s²]; zero by default (paper Section 5.2).
    """

    def __init__(
        self,
        urdf_path: str | os.PathLike[str] | None = None,
        *,
        tip_frame: str = DEFAULT_TIP_FRAME,
        task_axes: Sequence[int] = PLANAR_AXES,
        gravity: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        path = Path(urdf_path) if urdf_path is not None else default_urdf_path()
        if not path.is_file():
            raise FileNotFoundError(f"URDF not found: {path}")
        self.urdf_path = path
        self.model = pin.buildModelFromUrdf(str(path))
        gravity_vec = np.asarray(gravity, dtype=float)
        if gravity_vec.shape != (3,) or not np.all(np.isfinite(gravity_vec)):
            raise ValueError(f"gravity must be 3 finite numbers, got {gravity!r}")
        self.model.gravity.linear = gravity_vec
        if not self.model.existFrame(tip_frame):
            raise ValueError(f"frame {tip_frame!r} is not in {path.name}")
        self.tip_frame_id = self.model.getFrameId(tip_frame)
        axes = tuple(int(a) for a in task_axes)
        if not axes or len(set(axes)) != len(axes) or not all(0 <= a <= 2 for a in axes):
            raise ValueError(f"task_axes must be distinct values in 0..2, got {task_axes!r}")
        self.task_axes = axes
        self.data = self.model.createData()
        self.joint_names: tuple[str, ...] = tuple(self.model.names[1:])
        self.n = self.model.nv
        self.m = len(axes)
        if self.model.nq != self.model.nv:
            raise ValueError("only arms of revolute/prismatic joints (nq == nv) are supported")
        self.lower_limits = np.array(self.model.lowerPositionLimit, dtype=float)
        self.upper_limits = np.array(self.model.upperPositionLimit, dtype=float)
        self.effort_limits = np.array(self.model.effortLimit, dtype=float)
        self.velocity_limits = np.array(self.model.velocityLimit, dtype=float)

    def scratch_copy(self) -> ArmModel:
        """This arm with scratch ``data`` of its own (the model shared, read only): one per
        thread, without reading the URDF again."""
        other = copy.copy(self)
        other.data = self.model.createData()
        return other

    def with_gravity(self, gravity: Sequence[float]) -> ArmModel:
        """This arm under ``gravity`` [m/s²] (a model of its own; the URDF is not read again).

        Raises:
            ValueError: not 3 finite numbers.
        """
        vec = np.asarray(gravity, dtype=float)
        if vec.shape != (3,) or not np.all(np.isfinite(vec)):
            raise ValueError(f"gravity must be 3 finite numbers, got {gravity!r}")
        other = copy.copy(self)
        other.model = pin.Model(self.model)
        other.model.gravity.linear = vec
        other.data = other.model.createData()
        return other

    def gravity_torques(self, q: np.ndarray) -> np.ndarray | None:
        """G(θ) [N m] at each row of q (N×n) [rad], N×n; None when the arm has no gravity."""
        if not np.any(np.asarray(self.model.gravity.linear) != 0.0):
            return None
        q = np.atleast_2d(np.asarray(q, dtype=float))
        model, data = self.model, self.model.createData()
        return np.array([pin.computeGeneralizedGravity(model, data, row) for row in q])

    def speed_limits(self, max_joint_speed: float = 0.0) -> np.ndarray:
        """Largest plausible |θ̇| of each joint [rad/s].

        ``max_joint_speed`` > 0 sets every joint; 0 takes the URDF's velocity limits, and
        :data:`DEFAULT_MAX_JOINT_SPEED` for joints whose URDF gives none (0 or not finite).
        """
        if max_joint_speed > 0:
            return np.full(self.n, float(max_joint_speed))
        limits = self.velocity_limits.copy()
        limits[~(np.isfinite(limits) & (limits > 0))] = DEFAULT_MAX_JOINT_SPEED
        return limits

    # --- checks -------------------------------------------------------------------------
    def _q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            raise ValueError(f"expected {self.n} joint values, got shape {q.shape}")
        return q

    # --- quantities ---------------------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """H(θ), the joint-space inertia matrix [kg m²] (eq. 1), symmetric n×n."""
        return symmetric_from_upper(pin.crba(self.model, self.data, self._q(q)))

    def inverse_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """H(θ)⁻¹ [1/(kg m²)] from Pinocchio's ``computeMinverse`` (no generic inverse)."""
        return symmetric_from_upper(pin.computeMinverse(self.model, self.data, self._q(q)))

    def nonlinear_torque(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(θ, θ̇)θ̇ + G(θ) [N m] (eq. 1); equals C(θ, θ̇)θ̇ with the default zero gravity."""
        return np.array(pin.nonLinearEffects(self.model, self.data, self._q(q), self._q(dq)))

    def tip_position(self, q: np.ndarray) -> np.ndarray:
        """Tip position p(θ) in the task axes [m]."""
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return self.data.oMf[self.tip_frame_id].translation[list(self.task_axes)].copy()

    def link_points(self, q: np.ndarray) -> np.ndarray:
        """World positions [m] of every joint's origin (base joint first) and of the tip.

        Returns:
            (n + 1) × 3 array: the arm drawn as a polyline (viewers, animations).
        """
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        joints = [self.data.oMi[j].translation for j in range(1, self.model.njoints)]
        return np.array([*joints, self.data.oMf[self.tip_frame_id].translation])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Tip position Jacobian J(θ), m×n [m/rad]: ṗ = J θ̇ (eq. 3 transposed)."""
        J6 = pin.computeFrameJacobian(
            self.model, self.data, self._q(q), self.tip_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return J6[list(self.task_axes), :].copy()

    def jacobian_derivative(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """J̇(θ, θ̇), m×n [m/(rad s)], so that p̈ = J θ̈ + J̇ θ̇ (eq. 4)."""
        q, dq = self._q(q), self._q(dq)
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, dq)
        pin.updateFramePlacements(self.model, self.data)
        dJ6 = pin.getFrameJacobianTimeVariation(
            self.model, self.data, self.tip_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return dJ6[list(self.task_axes), :].copy()

    def kinematics(self, q: np.ndarray) -> Kinematics:
        """H, H⁻¹, J and the tip position at θ in one pass."""
        q = self._q(q)
        H = self.mass_matrix(q)
        H_inv = self.inverse_mass_matrix(q)
        J6 = pin.computeFrameJacobian(
            self.model, self.data, q, self.tip_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        tip = self.data.oMf[self.tip_frame_id].translation[list(self.task_axes)].copy()
        return Kinematics(H=H, H_inv=H_inv, J=J6[list(self.task_axes), :].copy(), tip=tip)

    def forward_dynamics(
        self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, tip_force: np.ndarray | None = None
    ) -> np.ndarray:
        """θ̈ [rad/s²] from H θ̈ + C θ̇ + G = τ + Jᵀ F (eq. 21), by Pinocchio's ``aba``.

        Args:
            tip_force: force on the tip in the task axes [N]; None for no contact.
        """
        q, dq, tau = self._q(q), self._q(dq), self._q(tau)
        if tip_force is not None:
            tau = tau + self.jacobian(q).T @ np.asarray(tip_force, dtype=float)
        return np.array(pin.aba(self.model, self.data, q, dq, tau))

    def kinetic_energy(self, q: np.ndarray, dq: np.ndarray) -> float:
        """½ θ̇ᵀ H θ̇ [J]."""
        dq = self._q(dq)
        return 0.5 * float(dq @ self.mass_matrix(q) @ dq)

    def within_limits(self, q: np.ndarray) -> bool:
        """True when every joint is inside its URDF position limits."""
        q = self._q(q)
        return bool(np.all(q >= self.lower_limits) and np.all(q <= self.upper_limits))
