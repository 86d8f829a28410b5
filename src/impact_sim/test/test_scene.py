"""The viewer's scene (pure) and its MarkerArray conversion, checked against independent maths."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from visualization_msgs.msg import Marker

from impact_dynamics import ArmModel
from impact_dynamics.model.robots import ROBOTS, load_robot
from impact_sim.scene import SceneStyle, impact_scene, world_vector, x_to_quaternion
from impact_sim.scene_msgs import MarkerArrayBuilder, to_marker_array

LINKS = (1.0, 1.0, 1.0)  # Table 1: two 1 m links, then 0.92 m + the 0.08 m end effector


def planar_points(q) -> np.ndarray:
    """Joint origins and tip of a planar 3R arm by summing link vectors (closed form)."""
    angle, p, pts = 0.0, np.zeros(2), [np.zeros(2)]
    for qi, length in zip(q, LINKS, strict=True):
        angle += qi
        p = p + length * np.array([math.cos(angle), math.sin(angle)])
        pts.append(p)
    return np.array(pts)


def rotate(quaternion, v) -> np.ndarray:
    """v rotated by the unit quaternion (x, y, z, w): v + 2w (u × v) + 2 u × (u × v)."""
    u, w = np.array(quaternion[:3]), quaternion[3]
    return v + 2 * w * np.cross(u, v) + 2 * np.cross(u, np.cross(u, v))


def by_ns(markers):
    return {m.ns: m for m in markers}


@pytest.mark.parametrize("q_deg", [(60, -60, -60), (10, 80, -120), (-45, 30, 95)])
def test_link_points_match_the_closed_form(q_deg):
    q = np.radians(q_deg)
    pts = ArmModel().link_points(q)
    assert pts.shape == (4, 3)
    np.testing.assert_allclose(pts[:, :2], planar_points(q), atol=1e-12)
    np.testing.assert_allclose(pts[:, 2], 0.0, atol=1e-15)


def test_scene_geometry():
    q = np.radians([60.0, -60.0, -60.0])
    pts = ArmModel().link_points(q)
    normal = (-0.6, 0.8)  # unnormalised on purpose: (-3, 4) / 5
    style = SceneStyle(force_scale=0.02)
    force = (-30.0, 40.0)  # 50 N along n
    path = [(1.9, 0.1), (1.95, 0.05), tuple(pts[-1, :2])]
    markers = by_ns(impact_scene(pts, (2.0, 0.5), normal, force, 4.9e-4, path, time=1.25,
                                 style=style))  # fmt: skip
    assert set(markers) == {"links", "joints", "wall", "force", "path", "label"}
    links = np.array(markers["links"].points)
    # One segment per link, each from one joint to the next.
    np.testing.assert_allclose(links[0::2], pts[:-1])
    np.testing.assert_allclose(links[1::2], pts[1:])
    np.testing.assert_allclose(np.array(markers["joints"].points), pts[:-1])
    wall = markers["wall"]
    n = np.array([-0.6, 0.8, 0.0])
    # The slab's x axis is the normal and its arm-side face passes through the wall point.
    np.testing.assert_allclose(rotate(wall.orientation, np.array([1.0, 0, 0])), n, atol=1e-12)
    face = np.array(wall.position) + 0.5 * wall.scale[0] * n
    np.testing.assert_allclose(face, [2.0, 0.5, 0.0], atol=1e-12)
    tail, head = (np.array(p) for p in markers["force"].points)
    np.testing.assert_allclose(tail, pts[-1])
    np.testing.assert_allclose(head - tail, [-0.6, 0.8, 0.0], atol=1e-12)  # 50 N × 0.02 m/N
    assert not markers["force"].delete
    assert len(markers["path"].points) == 3 and not markers["path"].delete
    assert markers["label"].text == "penetration 0.490 mm\nforce 50.0 N\nt = 1.250 s"


def test_nothing_drawn_without_force_or_path_and_bad_input_refused():
    pts = ArmModel().link_points(np.radians([60.0, -60.0, -60.0]))
    markers = by_ns(impact_scene(pts, (2.0, 0.0), (-1.0, 0.0), (0.0, 0.0), -0.002, [(1.0, 0.0)]))
    assert markers["force"].delete and markers["path"].delete
    assert markers["label"].text.startswith("gap 2.000 mm")
    with pytest.raises(ValueError, match="non-zero"):
        impact_scene(pts, (2.0, 0.0), (0.0, 0.0), (0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match="base and a tip"):
        impact_scene(pts[:1], (2.0, 0.0), (-1.0, 0.0), (0.0, 0.0), 0.0)


def test_builder_gives_the_same_messages_as_fresh_conversion():
    arm = ArmModel()
    builder = MarkerArrayBuilder()
    path: list[tuple[float, float]] = []
    for k, (q1, f) in enumerate([(60.0, 0.0), (61.0, 20.0), (62.0, 45.0), (60.5, 0.0)]):
        pts = arm.link_points(np.radians([q1, -60.0, -60.0]))
        path = [*path[-2:], (float(pts[-1, 0]), float(pts[-1, 1]))]  # grows, then slides
        specs = impact_scene(pts, (2.0, 0.0), (-1.0, 0.0), (f, 0.0), f * 1e-5, path)
        stamp = Time(sec=k, nanosec=1000 * k)
        built = builder.build(specs, stamp)
        fresh = to_marker_array(specs, stamp)
        # Field by field: CDR bytes may differ in their (uninitialised) alignment padding.
        assert built == fresh, k
        force = next(m for m in built.markers if m.ns == "force")
        assert force.action == (Marker.DELETE if f == 0.0 else Marker.ADD)
        assert all(m.header.frame_id == "world" for m in built.markers)


def test_x_to_quaternion_takes_x_onto_any_direction():
    rng = np.random.default_rng(24)
    axes = [(1.0, 0, 0), (-1.0, 0, 0), (0, 0, 1.0), (0, 0, -1.0)]
    directions = [*rng.normal(size=(20, 3)), *axes]
    for d in directions:
        d = np.asarray(d) / np.linalg.norm(d)
        q = x_to_quaternion(d)
        assert math.isclose(float(np.linalg.norm(q)), 1.0, rel_tol=1e-12)
        np.testing.assert_allclose(rotate(q, np.array([1.0, 0, 0])), d, atol=1e-12)
    # in the x-y plane: the yaw about z by the direction's angle, as planar arms were drawn
    a = 2.2
    np.testing.assert_allclose(
        x_to_quaternion(np.array([math.cos(a), math.sin(a), 0.0])),
        (0.0, 0.0, math.sin(a / 2), math.cos(a / 2)),
        atol=1e-12,
    )


def test_world_vector_places_task_axes():
    assert world_vector((1.0, 2.0), (0, 1)) == (1.0, 2.0, 0.0)
    assert world_vector((1.0, 2.0), (0, 2)) == (1.0, 0.0, 2.0)
    assert world_vector((1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match="task axes"):
        world_vector((1.0, 2.0), (0, 1, 2))


def test_a_spatial_arms_scene_is_drawn_in_3d():
    robot = load_robot("panda").arm
    pts = robot.link_points(np.array(ROBOTS["panda"].nominal_q))
    assert pts.shape == (robot.n + 1, 3) and np.ptp(pts[:, 2]) > 0.1  # not in a plane
    normal = (0.0, 0.6, 0.8)  # an oblique wall
    point = tuple(pts[-1] - 1e-3 * np.array(normal))
    force = (0.0, 12.0, 16.0)  # 20 N along n
    path = [tuple(pts[-1] + (0.0, 0.0, 0.01)), tuple(pts[-1])]
    style = SceneStyle(force_scale=0.01)
    markers = by_ns(impact_scene(pts, point, normal, force, 1e-3, path, style=style))
    links = np.array(markers["links"].points)
    np.testing.assert_allclose(links[1::2], pts[1:])
    wall = markers["wall"]
    n = np.array(normal)
    np.testing.assert_allclose(rotate(wall.orientation, np.array([1.0, 0, 0])), n, atol=1e-12)
    face = np.array(wall.position) + 0.5 * wall.scale[0] * n
    np.testing.assert_allclose(face, point, atol=1e-12)
    assert wall.scale[1] == wall.scale[2] == style.wall_height  # a square plane
    tail, head = (np.array(v) for v in markers["force"].points)
    np.testing.assert_allclose(tail, pts[-1])
    np.testing.assert_allclose(head - tail, 0.01 * np.array(force), atol=1e-12)
    np.testing.assert_allclose(np.array(markers["path"].points), path)
    assert markers["label"].text.startswith("penetration 1.000 mm\nforce 20.0 N")
