"""Kinematics and joint inertia of a serial chain of revolute joints, batched over configurations.

The n-joint planner (:mod:`.null_space`) evaluates thousands of configurations per call; through
Pinocchio each costs a few Python calls (``crba``, ``computeMinverse``, a frame Jacobian), so
here the same quantities are computed for N configurations in one numpy pass. The chain's
parameters are read from the Pinocchio model (bodies already merged over fixed joints);
Pinocchio stays the reference, and the tests check this module against its ``crba`` and frame
Jacobian.

For joint i with placement (Rᵢ⁰, tᵢ) in its parent joint's frame and unit axis aᵢ (in its own
frame), the world pose of joint frame i is

    Rᵢ = Rᵢ₋₁ Rᵢ⁰ Rot(aᵢ, θᵢ),   pᵢ = pᵢ₋₁ + Rᵢ₋₁ tᵢ,   zᵢ = Rᵢ aᵢ (world axis of joint i).

A point x carried by body i has position Jacobian columns zⱼ × (x − pⱼ) for j ≤ i and angular
columns zⱼ; the inertia matrix is (eq. 1)

    H = Σᵢ mᵢ J_{c,i}ᵀ J_{c,i} + J_{ω,i}ᵀ (Rᵢ Iᵢ Rᵢᵀ) J_{ω,i}

with Iᵢ the body's inertia about its centre of mass cᵢ = pᵢ + Rᵢ lᵢ (lever lᵢ).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .arm import ArmModel

#: Pinocchio's revolute joint models and their axis in the joint frame.
_REVOLUTE_AXES = {
    "JointModelRX": (1.0, 0.0, 0.0),
    "JointModelRY": (0.0, 1.0, 0.0),
    "JointModelRZ": (0.0, 0.0, 1.0),
}


@dataclass(frozen=True)
class SerialChain:
    """Immutable parameters of a serial chain of revolute joints (all arrays read-only).

    Attributes:
        rotations: Rᵢ⁰, n×3×3, joint placements' rotations in the parent joint frame.
        translations: tᵢ, n×3 [m].
        axes: aᵢ, n×3, unit joint axes in their own frame.
        masses: mᵢ, n [kg].
        levers: lᵢ, n×3 [m], centres of mass in the joint frames.
        inertias: Iᵢ, n×3×3 [kg m²], about the centres of mass, joint-frame axes.
        tip_joint: index (0-based) of the joint carrying the tip frame.
        tip_rotation, tip_translation: the tip frame's placement in that joint's frame.
        task_axes: world axes of the task rows (x, y for a planar arm; x, y, z otherwise).
    """

    rotations: np.ndarray
    translations: np.ndarray
    axes: np.ndarray
    masses: np.ndarray
    levers: np.ndarray
    inertias: np.ndarray
    tip_joint: int
    tip_rotation: np.ndarray
    tip_translation: np.ndarray
    task_axes: tuple[int, ...]

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.masses.size)

    @classmethod
    def from_arm(cls, arm: ArmModel) -> SerialChain:
        """Read the chain of ``arm``.

        Raises:
            ValueError: a joint is not revolute, or the joints do not form one chain in order.
        """
        model = arm.model
        rotations, translations, axes = [], [], []
        masses, levers, inertias = [], [], []
        for i in range(1, model.njoints):
            if model.parents[i] != i - 1:
                raise ValueError(f"joint {model.names[i]} does not continue the chain")
            joint = model.joints[i]
            name = joint.shortname()
            if name in _REVOLUTE_AXES:
                axis = np.array(_REVOLUTE_AXES[name])
            elif name == "JointModelRevoluteUnaligned":
                axis = np.asarray(joint.extract().axis, dtype=float)
                axis = axis / np.linalg.norm(axis)
            else:
                raise ValueError(f"joint {model.names[i]} is {name}: only revolute joints")
            placement = model.jointPlacements[i]
            rotations.append(np.array(placement.rotation))
            translations.append(np.array(placement.translation))
            axes.append(axis)
            inertia = model.inertias[i]
            masses.append(float(inertia.mass))
            levers.append(np.array(inertia.lever))
            inertias.append(np.array(inertia.inertia))
        frame = model.frames[arm.tip_frame_id]
        if not 1 <= frame.parentJoint < model.njoints:
            raise ValueError("the tip frame is not carried by a joint of the chain")
        arrays = [
            np.array(rotations),
            np.array(translations),
            np.array(axes),
            np.array(masses),
            np.array(levers),
            np.array(inertias),
        ]
        tip_rotation = np.array(frame.placement.rotation)
        tip_translation = np.array(frame.placement.translation)
        for array in (*arrays, tip_rotation, tip_translation):
            array.setflags(write=False)
        return cls(
            *arrays,
            tip_joint=int(frame.parentJoint) - 1,
            tip_rotation=tip_rotation,
            tip_translation=tip_translation,
            task_axes=tuple(arm.task_axes),
        )

    # --- kinematics ----------------------------------------------------------------------
    def _frames(self, q: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (N×count×3×3) and origins (N×count×3) of the first ``count`` joints."""
        N = q.shape[0]
        R = np.empty((N, count, 3, 3))
        p = np.empty((N, count, 3))
        R_prev = np.broadcast_to(np.eye(3), (N, 3, 3))
        p_prev = np.zeros((N, 3))
        for i in range(count):
            p_i = p_prev + R_prev @ self.translations[i]
            R_i = (R_prev @ self.rotations[i]) @ _axis_rotation(self.axes[i], q[:, i])
            R[:, i], p[:, i] = R_i, p_i
            R_prev, p_prev = R_i, p_i
        return R, p

    def _check(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != self.n:
            raise ValueError(f"q must have shape (N, {self.n}), got {q.shape}")
        return q

    def tip_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (N×m) [m] and its position Jacobian J (N×m×n) [m/rad] in the task axes."""
        q = self._check(q)
        count = self.tip_joint + 1
        R, p = self._frames(q, count)
        tip = p[:, -1] + R[:, -1] @ self.tip_translation
        J = np.zeros((q.shape[0], 3, self.n))
        z = np.einsum("nkij,kj->nki", R, self.axes[:count])
        J[:, :, :count] = np.swapaxes(_cross(z, tip[:, None, :] - p), 1, 2)
        rows = list(self.task_axes)
        return tip[:, rows], J[:, rows, :]

    def tip_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotation (N×3×3) and position (N×3) [m] of the tip frame."""
        q = self._check(q)
        R, p = self._frames(q, self.tip_joint + 1)
        return R[:, -1] @ self.tip_rotation, p[:, -1] + R[:, -1] @ self.tip_translation

    def dynamics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """H (N×n×n) [kg m²], tip position (N×m) [m] and J (N×m×n) [m/rad] at q (N×n) [rad]."""
        q = self._check(q)
        N, n = q.shape
        R, p = self._frames(q, n)
        z = np.einsum("nkij,kj->nki", R, self.axes)  # world joint axes, N×n×3
        H = np.zeros((N, n, n))
        for i in range(n):
            k = i + 1
            com = p[:, i] + R[:, i] @ self.levers[i]
            Jc = _cross(z[:, :k], com[:, None, :] - p[:, :k])  # N×k×3 (columns as rows)
            inertia_world = R[:, i] @ self.inertias[i] @ np.swapaxes(R[:, i], 1, 2)
            Zi = z[:, :k]
            H[:, :k, :k] += self.masses[i] * (Jc @ np.swapaxes(Jc, 1, 2))
            H[:, :k, :k] += Zi @ inertia_world @ np.swapaxes(Zi, 1, 2)
        t = self.tip_joint
        tip = p[:, t] + R[:, t] @ self.tip_translation
        J = np.zeros((N, 3, n))
        J[:, :, : t + 1] = np.swapaxes(_cross(z[:, : t + 1], tip[:, None, :] - p[:, : t + 1]), 1, 2)
        rows = list(self.task_axes)
        return H, tip[:, rows], J[:, rows, :]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis (numpy's ``cross`` costs several times more at these sizes)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def _axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rot(a, θ) for a unit axis a and angles θ (N) [rad]: N×3×3 (Rodrigues' formula)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = axis
    if x == 0.0 and y == 0.0:  # about ±z, the common case
        R = np.zeros((angle.size, 3, 3))
        R[:, 0, 0] = R[:, 1, 1] = c
        R[:, 0, 1] = -z * s
        R[:, 1, 0] = z * s
        R[:, 2, 2] = 1.0
        return R
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + s[:, None, None] * K + (1.0 - c)[:, None, None] * (K @ K)
