"""``tf2_msgs/TFMessage`` from :class:`impact_dynamics.model.link_frames.LinkFrames` (messages,
no rclpy).

Shared by the simulator (live ``/tf`` and ``/tf_static``) and the main job (the recording).
:class:`TfMessageBuilder` keeps one ``TransformStamped`` per moving joint, names filled once,
and rewrites only the stamp and the poses for each instant.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped

from impact_dynamics.model.link_frames import FrameTransform, LinkFrames
from tf2_msgs.msg import TFMessage


def _fill(ts: TransformStamped, translation: np.ndarray, rotation: np.ndarray) -> None:
    t, r = ts.transform.translation, ts.transform.rotation
    t.x, t.y, t.z = (float(v) for v in translation)
    r.x, r.y, r.z, r.w = (float(v) for v in rotation)


def _stamped(parent: str, child: str) -> TransformStamped:
    ts = TransformStamped()
    ts.header.frame_id = parent
    ts.child_frame_id = child
    return ts


def static_message(
    transforms: tuple[FrameTransform, ...], stamp: Time, prefix: str = ""
) -> TFMessage:
    """A TFMessage of ``transforms`` (the fixed joints: ``/tf_static``) stamped ``stamp``,
    every frame name after ``prefix`` (robot_state_publisher's ``frame_prefix``)."""
    out = []
    for f in transforms:
        ts = _stamped(prefix + f.parent, prefix + f.child)
        ts.header.stamp = stamp
        _fill(ts, f.translation, f.rotation)
        out.append(ts)
    return TFMessage(transforms=out)


class TfMessageBuilder:
    """The ``/tf`` message of an arm's moving joints, rewritten in place for each instant.

    The returned message is the builder's own: publish or serialize it before the next call.

    Args:
        frames: the arm's :class:`LinkFrames` (its own Pinocchio data).
        prefix: put before every frame name (robot_state_publisher's ``frame_prefix``: two
            arms in one ``/tf``, e.g. ``left/``); empty: the URDF's names.
    """

    def __init__(self, frames: LinkFrames, prefix: str = "") -> None:
        self.frames = frames
        self.prefix = prefix
        self._msg = TFMessage(
            transforms=[_stamped(prefix + p, prefix + c) for p, c in frames.moving]
        )

    def static(self, stamp: Time) -> TFMessage:
        """The ``/tf_static`` message (a new one) of the arm's fixed joints."""
        return static_message(self.frames.static, stamp, self.prefix)

    def build(self, q: np.ndarray, stamp: Time) -> TFMessage:
        """The moving joints' transforms at θ = ``q`` [rad], stamped ``stamp``."""
        translations, rotations = self.frames.transforms(q)
        for ts, t, r in zip(self._msg.transforms, translations, rotations, strict=True):
            ts.header.stamp = stamp
            _fill(ts, t, r)
        return self._msg
