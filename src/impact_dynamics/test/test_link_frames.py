"""LinkFrames (the /tf of every URDF joint) against the URDF itself and Pinocchio's frames.

Two independent references: the URDF read with ElementTree (each joint's origin xyz/rpy and
axis turned into a transform with numpy, no Pinocchio), and Pinocchio's world placement of the
tip frame, which the composed chain of transforms must reproduce.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from impact_common.tf_consumer import quaternion_matrix
from impact_dynamics.model.link_frames import LinkFrames
from impact_dynamics.model.robots import ROBOTS, load_robot


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))  # fmt: skip
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _urdf_transforms(path, q_by_joint: dict[str, float]) -> dict[tuple[str, str], np.ndarray]:
    """(parent, child) → 4×4 transform of each URDF joint at the given joint values."""
    out = {}
    for joint in ET.parse(path).getroot().iter("joint"):
        origin = joint.find("origin")
        xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else
                                  "0 0 0").split()]  # fmt: skip
        rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else
                                  "0 0 0").split()]  # fmt: skip
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = _rpy(*rpy), xyz
        kind = joint.get("type")
        if kind != "fixed":
            axis_el = joint.find("axis")
            axis = np.array([float(v) for v in (axis_el.get("xyz") if axis_el is not None
                                                else "1 0 0").split()])  # fmt: skip
            motion = np.eye(4)
            value = q_by_joint[joint.get("name")]
            if kind in ("revolute", "continuous"):
                motion[:3, :3] = _axis_angle(axis, value)
            else:  # prismatic
                motion[:3, 3] = value * axis / np.linalg.norm(axis)
            T = T @ motion
        out[(joint.find("parent").get("link"), joint.find("child").get("link"))] = T
    return out


def _matrix(translation: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = quaternion_matrix(*rotation), translation
    return T


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_every_urdf_joint_is_one_transform_equal_to_the_urdf(robot):
    arm = load_robot(robot).arm
    frames = LinkFrames(arm)
    rng = np.random.default_rng(24)
    for _ in range(5):
        q = rng.uniform(np.maximum(arm.lower_limits, -3), np.minimum(arm.upper_limits, 3))
        expected = _urdf_transforms(arm.urdf_path, dict(zip(arm.joint_names, q, strict=True)))
        got = {(s.parent, s.child): _matrix(s.translation, s.rotation) for s in frames.static}
        got |= {(m.parent, m.child): _matrix(m.translation, m.rotation)
                for m in frames.moving_transforms(q)}  # fmt: skip
        assert set(got) == set(expected)  # one transform per URDF joint, parent → child
        for key, T in expected.items():
            np.testing.assert_allclose(got[key], T, atol=1e-12, err_msg=str(key))
    assert len(frames.moving) == arm.n
    assert all(abs(np.linalg.norm(s.rotation) - 1) < 1e-15 for s in frames.static)


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_the_composed_chain_is_pinocchios_tip_placement(robot):
    arm = load_robot(robot).arm
    frames = LinkFrames(arm)
    tip = arm.model.frames[arm.tip_frame_id].name
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.uniform(np.maximum(arm.lower_limits, -3), np.minimum(arm.upper_limits, 3))
        edges = {s.child: s for s in (*frames.static, *frames.moving_transforms(q))}
        T, frame = np.eye(4), tip
        while frame != "world":
            T = _matrix(edges[frame].translation, edges[frame].rotation) @ T
            frame = edges[frame].parent
        pin.framesForwardKinematics(arm.model, arm.data, q)
        oMf = arm.data.oMf[arm.tip_frame_id]
        np.testing.assert_allclose(T[:3, 3], oMf.translation, atol=1e-12)
        np.testing.assert_allclose(T[:3, :3], oMf.rotation, atol=1e-12)


def test_a_wrong_joint_count_is_refused():
    with pytest.raises(ValueError, match="expected 3 joint values"):
        LinkFrames(load_robot("paper_3r").arm).transforms(np.zeros(4))
