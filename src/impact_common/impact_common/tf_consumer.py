"""A minimal tf consumer for tests: compose ``TransformStamped`` chains with numpy, no tf2.

Independent of the suite's own kinematics on purpose (no Pinocchio, no :mod:`impact_dynamics`):
the tests check what the simulator and the recordings publish on ``/tf`` and ``/tf_static``
by composing the received transforms up to a frame and comparing with the tip the simulator
reports. Messages are read by duck typing (``transforms[i].header.frame_id``,
``.child_frame_id``, ``.transform.translation``/``.rotation``), so the ROS messages and the
decoded MCAP ones both work.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """3×3 rotation matrix of the quaternion (x, y, z, w) (normalised here)."""
    n = float(np.sqrt(x * x + y * y + z * z + w * w))
    if not n > 0.0:
        raise ValueError("zero quaternion")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


class TfTree:
    """The latest transform of every child frame, from TFMessages; poses composed on demand."""

    def __init__(self) -> None:
        #: child frame → (parent frame, R 3×3, t [m]).
        self.edges: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}

    def add(self, transforms: Iterable[Any]) -> None:
        """Take ``TransformStamped``-like items (a TFMessage's ``transforms``)."""
        for ts in transforms:
            t, r = ts.transform.translation, ts.transform.rotation
            self.edges[ts.child_frame_id] = (
                ts.header.frame_id,
                quaternion_matrix(r.x, r.y, r.z, r.w),
                np.array([t.x, t.y, t.z], dtype=float),
            )

    def chain(self, frame: str, root: str = "world") -> list[str]:
        """The frames from ``root`` down to ``frame`` (KeyError when the tree does not join)."""
        path = [frame]
        while path[-1] != root:
            if len(path) > len(self.edges) + 1:
                raise KeyError(f"{frame!r}: a cycle in the tree")
            path.append(self.edges[path[-1]][0])
        return path[::-1]

    def pose(self, frame: str, root: str = "world") -> tuple[np.ndarray, np.ndarray]:
        """(R, t): the pose of ``frame`` in ``root``, p_root = R p_frame + t [m]."""
        R, t = np.eye(3), np.zeros(3)
        for child in self.chain(frame, root)[1:]:
            _parent, R_c, t_c = self.edges[child]
            t = t + R @ t_c
            R = R @ R_c
        return R, t
