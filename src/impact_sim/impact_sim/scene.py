"""What a 3-D viewer draws of the simulation: the arm, the wall, the contact force, the tip's path.

Pure geometry (no ROS): :func:`impact_scene` turns one instant (the arm's joint and tip
positions, the wall, the wall's force on the tip, the penetration) into :class:`MarkerSpec`
rows, one per ``visualization_msgs/Marker``; :mod:`impact_sim.scene_msgs` converts them. The
simulator publishes them live from a timer (``/impact_sim/markers``) and the main job writes the
same scene into its recording, so what Foxglove or RViz show is computed once, here.

Conventions: frame ``world``, metres; any arm: vectors are world x, y, z (a planar arm's x, y
get z = 0; :func:`world_vector` places task-space values on their world axes); n is the wall's
outward normal (toward the arm), the wall's force on the tip is f n with f ≥ 0 [N]. The wall is
drawn as a slab whose arm-side face is the wall's plane.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Vec3 = tuple[float, float, float]
RGBA = tuple[float, float, float, float]

#: Marker kinds, named as visualization_msgs/Marker's type constants (lower case).
KINDS = ("arrow", "cube", "line_strip", "line_list", "sphere_list", "text_view_facing")

LINK_COLOR: RGBA = (0.20, 0.45, 0.85, 1.0)
JOINT_COLOR: RGBA = (0.15, 0.15, 0.15, 1.0)
WALL_COLOR: RGBA = (0.55, 0.55, 0.55, 0.6)
FORCE_COLOR: RGBA = (0.90, 0.15, 0.10, 1.0)
PATH_COLOR: RGBA = (0.95, 0.60, 0.05, 1.0)
TEXT_COLOR: RGBA = (0.05, 0.05, 0.05, 1.0)


@dataclass(frozen=True)
class MarkerSpec:
    """One marker: what ``visualization_msgs/Marker`` needs, without ROS types.

    Attributes:
        ns: namespace (``links``, ``joints``, ``wall``, ``force``, ``path``, ``label``).
        id: id within the namespace.
        kind: one of :data:`KINDS`.
        points: vertices [m] (lines, sphere lists, a two-point arrow: tail, head).
        position: pose position [m] (cube, text).
        orientation: pose orientation quaternion (x, y, z, w).
        scale: Marker.scale [m] (meaning depends on the kind, as in visualization_msgs).
        color: RGBA in 0..1.
        text: the label of a text marker.
        delete: True: remove this (ns, id) instead of drawing it (no force, too short a path).
    """

    ns: str
    id: int
    kind: str
    points: tuple[Vec3, ...] = ()
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    color: RGBA = (1.0, 1.0, 1.0, 1.0)
    text: str = ""
    delete: bool = False


@dataclass(frozen=True)
class SceneStyle:
    """Sizes of the drawing.

    Attributes:
        force_scale: arrow length per newton of wall force [m/N].
        link_width: line width of the links [m].
        joint_diameter: sphere diameter at each joint [m].
        wall_thickness: depth of the wall slab behind its surface [m].
        wall_height: extent of the wall along the surface, in the arm's plane (a spatial
            arm's wall: along both directions of its plane) [m].
        wall_depth: extent of a planar arm's wall out of the arm's plane (z) [m].
        path_width: line width of the tip's path [m].
        text_height: height of the label's letters [m].
    """

    force_scale: float = 0.01
    link_width: float = 0.04
    joint_diameter: float = 0.09
    wall_thickness: float = 0.05
    wall_height: float = 2.0
    wall_depth: float = 0.6
    path_width: float = 0.01
    text_height: float = 0.08


def _vec3(p: Sequence[float]) -> Vec3:
    return (float(p[0]), float(p[1]), float(p[2]) if len(p) > 2 else 0.0)


def world_vector(values: Sequence[float], axes: Sequence[int] = (0, 1, 2)) -> Vec3:
    """A task-space vector as world (x, y, z): ``values[i]`` on world axis ``axes[i]``, 0 elsewhere.

    Args:
        values: m task-space components (m = len(axes)).
        axes: the world axis (0 = x, 1 = y, 2 = z) of each component (an arm's ``task_axes``).
    """
    if len(values) != len(axes):
        raise ValueError(f"{len(values)} values for {len(axes)} task axes")
    out = [0.0, 0.0, 0.0]
    for axis, v in zip(axes, values, strict=True):
        out[axis] = float(v)
    return (out[0], out[1], out[2])


def x_to_quaternion(direction: Sequence[float]) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of the shortest rotation taking the x axis onto ``direction``.

    ``direction`` is a unit 3-vector. For a direction in the x-y plane this is the rotation
    about z by its angle, (0, 0, sin(a/2), cos(a/2)); for −x it is the half turn about z.
    """
    x, y, z = (float(v) for v in direction)
    w = 1.0 + x  # q ∝ (x̂ × d, 1 + x̂·d)
    if w < 1e-12:
        return (0.0, 0.0, 1.0, 0.0)
    norm = math.sqrt(z * z + y * y + w * w)
    return (0.0, -z / norm, y / norm, w / norm)


def impact_scene(
    points: np.ndarray,
    wall_point: Sequence[float],
    wall_normal: Sequence[float],
    force: Sequence[float],
    penetration: float,
    path: np.ndarray | Sequence[Sequence[float]] = (),
    *,
    time: float | None = None,
    style: SceneStyle | None = None,
) -> list[MarkerSpec]:
    """The markers of one instant.

    Args:
        points: (k + 1) × 2 or 3 positions [m]: each joint's origin, base first, then the tip
            (:meth:`impact_dynamics.ArmModel.link_points`).
        wall_point: a point of the wall's surface (x, y[, z]) [m].
        wall_normal: the wall's outward normal n (x, y[, z]), toward the arm (normalised here).
        force: the wall's force on the tip (x, y[, z]) [N] (f n; zero out of contact).
        penetration: x = (p_wall − p_tip)·n [m], > 0 inside the wall.
        path: earlier tip positions (x, y[, z]) [m], oldest first.

    Two-component vectors are a planar arm's x, y (z = 0), and its wall is ``wall_height``
    along the surface and ``wall_depth`` out of the plane; a three-component normal draws a
    square of ``wall_height``.
        time: sim time [s] shown in the label, if given.
        style: sizes; :class:`SceneStyle` defaults when None.

    Returns:
        Markers ``links`` (one line per link), ``joints`` (spheres), ``wall`` (a slab whose
        arm-side face is the wall's surface), ``force`` (arrow from the tip along the force,
        ``force_scale`` m per N; deleted when the force is zero), ``path`` (the tip's path;
        deleted below two points) and ``label`` (penetration, or the gap out of contact, [mm]
        and force [N], above the tip).
    """
    style = style or SceneStyle()
    pts = [_vec3(p) for p in np.asarray(points, dtype=float)]
    if len(pts) < 2:
        raise ValueError(f"need at least a base and a tip, got {len(pts)} points")
    spatial = len(wall_normal) > 2
    # Plain floats, not numpy: a handful of 3-vectors, and the marker timer runs this at 50 Hz.
    nx, ny, nz = _vec3(wall_normal)
    norm = math.hypot(nx, ny, nz)
    if not norm > 0.0:
        raise ValueError(f"wall normal must be non-zero, got {list(wall_normal)}")
    n = (nx / norm, ny / norm, nz / norm)
    tip = pts[-1]
    segments = tuple(p for a, b in itertools.pairwise(pts) for p in (a, b))
    markers = [
        MarkerSpec(
            "links", 0, "line_list", segments, scale=(style.link_width, 0, 0), color=LINK_COLOR
        ),
        MarkerSpec(
            "joints",
            0,
            "sphere_list",
            tuple(pts[:-1]),
            scale=(style.joint_diameter,) * 3,
            color=JOINT_COLOR,
        ),
    ]
    # The slab's x axis is along n; its centre sits half a thickness behind the surface.
    half = 0.5 * style.wall_thickness
    centre = tuple(p - half * ni for p, ni in zip(_vec3(wall_point), n, strict=True))
    markers.append(
        MarkerSpec(
            "wall",
            0,
            "cube",
            position=_vec3(centre),
            orientation=x_to_quaternion(n),
            scale=(
                style.wall_thickness,
                style.wall_height,
                style.wall_height if spatial else style.wall_depth,
            ),
            color=WALL_COLOR,
        )
    )
    f = _vec3(force)
    magnitude = math.hypot(*f)
    head = _vec3([t + style.force_scale * fi for t, fi in zip(tip, f, strict=True)])
    markers.append(
        MarkerSpec(
            "force",
            0,
            "arrow",
            (tip, head),
            # Arrow from points: shaft diameter, head diameter, head length.
            scale=(0.02, 0.05, 0.05),
            color=FORCE_COLOR,
            delete=magnitude == 0.0,
        )
    )
    trail = tuple(map(_vec3, path))
    markers.append(
        MarkerSpec(
            "path",
            0,
            "line_strip",
            trail,
            scale=(style.path_width, 0, 0),
            color=PATH_COLOR,
            delete=len(trail) < 2,
        )
    )
    depth = (
        f"penetration {penetration * 1e3:.3f} mm"
        if penetration >= 0.0
        else f"gap {-penetration * 1e3:.3f} mm"
    )
    label = f"{depth}\nforce {magnitude:.1f} N"
    if time is not None:
        label += f"\nt = {time:.3f} s"
    markers.append(
        MarkerSpec(
            "label",
            0,
            "text_view_facing",
            position=(tip[0] + 0.3 * n[0], tip[1] + 0.3 * n[1], tip[2] + 0.3 * n[2] + 0.25),
            scale=(0.0, 0.0, style.text_height),
            color=TEXT_COLOR,
            text=label,
        )
    )
    return markers
