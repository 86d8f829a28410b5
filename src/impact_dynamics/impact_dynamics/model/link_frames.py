"""Every URDF joint as a parent link → child link transform: what ``/tf`` and ``/tf_static`` carry.

A viewer (RViz, Foxglove) draws a URDF by placing each link with the transforms of the joints
between it and the root, as ``robot_state_publisher`` publishes them: one transform per URDF
joint, from the parent link's frame to the child link's frame. For a fixed joint that transform
never changes (``/tf_static``); for a moving joint i it is

    T_parent_child(θ_i) = P⁻¹ · ⁱ⁻¹M_i(θ_i) · C

with ⁱ⁻¹M_i Pinocchio's joint placement relative to its parent joint (the URDF origin times the
joint's motion), P the parent link's placement in the parent joint's frame and C the child link's
placement in joint i's frame (both constant). Pure: Pinocchio and numpy, no ROS.

Conventions: translations [m], rotations as unit quaternions (x, y, z, w), frames named by the
URDF's link names; the tree's root is ``world`` (a URDF whose root link has another name gets an
identity ``world`` → root transform, static).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .arm import ArmModel

#: Frame of the world, the root of every published tree (the markers' frame too).
WORLD_FRAME = "world"


@dataclass(frozen=True)
class FrameTransform:
    """The pose of ``child`` in ``parent``: p_parent = R p_child + t.

    Attributes:
        parent: parent frame (a URDF link, or ``world``).
        child: child frame (a URDF link).
        translation: t, the child's origin in the parent frame [m], shape (3,).
        rotation: R as a unit quaternion (x, y, z, w), shape (4,).
    """

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray


def _quaternion(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w), w ≥ 0, of a 3×3 rotation matrix."""
    xyzw = np.array(pin.Quaternion(rotation).coeffs(), dtype=float)
    xyzw /= np.linalg.norm(xyzw)
    return -xyzw if xyzw[3] < 0.0 else xyzw


@dataclass(frozen=True)
class _MovingJoint:
    parent: str
    child: str
    joint: int  # Pinocchio joint index
    before: pin.SE3  # P⁻¹
    after: pin.SE3  # C


class LinkFrames:
    """The parent → child transform of every URDF joint of an arm, at any configuration.

    Keeps its own Pinocchio data (not the arm's): one instance per thread.

    Args:
        arm: the arm (its immutable model is shared, its scratch data is not).

    Attributes:
        static: the fixed joints' transforms (and ``world`` → root when the root link is not
            ``world``), constant.
        moving: (parent, child) of each moving joint, in the order of :meth:`transforms`'s rows.
    """

    def __init__(self, arm: ArmModel) -> None:
        model = arm.model
        self._model = model
        self._data = model.createData()
        frames = model.frames
        static: list[FrameTransform] = []
        moving: list[_MovingJoint] = []
        for frame in frames:
            if frame.type != pin.FrameType.BODY:
                continue
            joint_frame = frames[frame.parentFrame]
            if joint_frame.name == "universe":  # the URDF's root link
                if frame.name != WORLD_FRAME:
                    static.append(
                        FrameTransform(
                            WORLD_FRAME, frame.name, np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
                        )
                    )
                continue
            parent = frames[joint_frame.parentFrame]
            if joint_frame.type == pin.FrameType.FIXED_JOINT:
                # Both links hang on the same Pinocchio joint: their relative pose is constant.
                relative = parent.placement.inverse() * frame.placement
                static.append(
                    FrameTransform(
                        parent.name,
                        frame.name,
                        np.array(relative.translation, dtype=float),
                        _quaternion(relative.rotation),
                    )
                )
            elif joint_frame.type == pin.FrameType.JOINT:
                moving.append(
                    _MovingJoint(
                        parent.name,
                        frame.name,
                        int(joint_frame.parentJoint),
                        parent.placement.inverse(),
                        frame.placement.copy(),
                    )
                )
            else:
                raise ValueError(f"link {frame.name!r} hangs on an unsupported frame type")
        self.static: tuple[FrameTransform, ...] = tuple(static)
        self._moving = tuple(moving)
        self.moving: tuple[tuple[str, str], ...] = tuple((m.parent, m.child) for m in moving)

    def transforms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The moving joints' transforms at θ.

        Args:
            q: joint positions θ [rad or m], the arm's n values.

        Returns:
            (translations, rotations): k × 3 [m] and k × 4 unit quaternions (x, y, z, w), row i
            the pose of ``moving[i][1]`` in ``moving[i][0]``.
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (self._model.nq,):
            raise ValueError(f"expected {self._model.nq} joint values, got shape {q.shape}")
        pin.forwardKinematics(self._model, self._data, q)
        k = len(self._moving)
        translations = np.empty((k, 3))
        rotations = np.empty((k, 4))
        for i, m in enumerate(self._moving):
            pose = m.before * self._data.liMi[m.joint] * m.after
            translations[i] = pose.translation
            rotations[i] = _quaternion(pose.rotation)
        return translations, rotations

    def moving_transforms(self, q: np.ndarray) -> list[FrameTransform]:
        """:meth:`transforms` at θ as :class:`FrameTransform` rows."""
        translations, rotations = self.transforms(q)
        return [
            FrameTransform(parent, child, t, r)
            for (parent, child), t, r in zip(self.moving, translations, rotations, strict=True)
        ]
