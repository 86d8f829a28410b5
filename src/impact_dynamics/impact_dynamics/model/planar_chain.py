"""Closed-form dynamics and kinematics of a planar serial chain of revolute z joints, batched.

:class:`PlanarChainDynamics` computes the joint-space inertia H(θ) (eq. 1), the tip Jacobian
J(θ) and the tip position of many configurations in one numpy pass, with no Pinocchio ``data``
shared (immutable arrays only, thread-safe). Its parameters are read from the Pinocchio model
(:meth:`PlanarChainDynamics.from_arm`); the tests check it against Pinocchio's ``crba`` and
frame Jacobian. The planner's search (:mod:`.self_motion`) and the simulator's closed-form tip
(:mod:`.planar_tip`) build on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .arm import ArmModel


@dataclass(frozen=True)
class PlanarChainDynamics:
    """H(θ) and J(θ) of a planar serial chain of revolute z joints, batched over configurations.

    Body i (joint i's child) has mass mᵢ [kg], centre of mass at (cxᵢ, cyᵢ) [m] in its joint
    frame, and inertia izzᵢ [kg m²] about its centre of mass. Joint i+1 sits ``link_lengths[i]``
    [m] along body i's x axis; the tip ``tip_length`` [m] along the last body's x axis.

    With absolute angles αᵢ = θ₁ + … + θᵢ, point x on body i has Jacobian columns
    z × (x − pⱼ) for joints j ≤ i, and H = Σᵢ mᵢ J_{c,i}ᵀ J_{c,i} + izzᵢ J_{ω,i}ᵀ J_{ω,i} (eq. 1).
    """

    link_lengths: tuple[float, ...]
    tip_length: float
    masses: tuple[float, ...]
    com: tuple[tuple[float, float], ...]
    izz: tuple[float, ...]

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.masses)

    @classmethod
    def from_arm(cls, arm: ArmModel) -> PlanarChainDynamics:
        """Read the chain's parameters from a Pinocchio arm (bodies merged over fixed joints).

        Raises:
            ValueError: the arm is not a planar chain of revolute z joints with world x/y task
                axes and joint frames offset along their parent's x axis.
        """
        model = arm.model
        if tuple(arm.task_axes) != (0, 1):
            raise ValueError("the planar chain needs task axes (x, y)")
        lengths: list[float] = []
        masses, com, izz = [], [], []
        for i in range(1, model.njoints):
            if model.joints[i].shortname() != "JointModelRZ":
                raise ValueError(f"joint {model.names[i]} is not a revolute joint about z")
            placement = model.jointPlacements[i]
            if not np.allclose(placement.rotation, np.eye(3), atol=1e-12):
                raise ValueError(f"joint {model.names[i]} has a rotated placement")
            t = np.asarray(placement.translation)
            if abs(t[1]) > 1e-12 or abs(t[2]) > 1e-12:
                raise ValueError(f"joint {model.names[i]} is not offset along its parent's x")
            if i > 1:
                lengths.append(float(t[0]))
            elif np.linalg.norm(t) > 1e-12:
                raise ValueError("the first joint must sit at the world origin")
            inertia = model.inertias[i]
            masses.append(float(inertia.mass))
            com.append((float(inertia.lever[0]), float(inertia.lever[1])))
            izz.append(float(inertia.inertia[2, 2]))
        frame = model.frames[arm.tip_frame_id]
        if frame.parentJoint != model.njoints - 1:
            raise ValueError("the tip frame must be attached to the last joint")
        tip = np.asarray(frame.placement.translation)
        if abs(tip[1]) > 1e-12 or abs(tip[2]) > 1e-12:
            raise ValueError("the tip must lie on the last body's x axis")
        return cls(tuple(lengths), float(tip[0]), tuple(masses), tuple(com), tuple(izz))

    def kinematics_batch(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """H [kg m²] (N×n×n), J [m/rad] (N×2×n) and tip position [m] (N×2) for q (N×n) [rad]."""
        q = np.asarray(q, dtype=float)
        n = self.n
        if q.ndim != 2 or q.shape[1] != n:
            raise ValueError(f"q must have shape (N, {n}), got {q.shape}")
        alpha = np.cumsum(q, axis=1)
        c, s = np.cos(alpha), np.sin(alpha)
        joints = np.zeros((q.shape[0], n, 2))
        for i, length in enumerate(self.link_lengths):
            joints[:, i + 1, 0] = joints[:, i, 0] + length * c[:, i]
            joints[:, i + 1, 1] = joints[:, i, 1] + length * s[:, i]
        tip = joints[:, -1, :] + self.tip_length * np.stack((c[:, -1], s[:, -1]), axis=1)
        H = np.zeros((q.shape[0], n, n))
        for i in range(n):
            cx, cy = self.com[i]
            point = joints[:, i, :] + np.stack(
                (cx * c[:, i] - cy * s[:, i], cx * s[:, i] + cy * c[:, i]), axis=1
            )
            Jc = _point_jacobian(point, joints[:, : i + 1, :])  # N×2×(i+1)
            H[:, : i + 1, : i + 1] += self.masses[i] * np.einsum("nki,nkj->nij", Jc, Jc)
            H[:, : i + 1, : i + 1] += self.izz[i]
        J = _point_jacobian(tip, joints)
        return H, J, tip


def _point_jacobian(point: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Columns z × (point − pⱼ): N×2×k for point N×2 and joint positions N×k×2 [m/rad]."""
    d = point[:, None, :] - joints
    return np.stack((-d[:, :, 1], d[:, :, 0]), axis=1)
