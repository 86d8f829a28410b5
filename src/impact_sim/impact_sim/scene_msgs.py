"""``visualization_msgs/MarkerArray`` from :mod:`impact_sim.scene`'s markers (messages, no rclpy).

Shared by the simulator (live ``/impact_sim/markers``) and the main job (the recording).
:class:`MarkerArrayBuilder` keeps its message objects and the ``Point`` of each vertex it has
seen, so the simulator's timer only writes what changed (a fresh message with a fresh ``Point``
per vertex costs several times more than publishing it).
"""

from __future__ import annotations

from collections.abc import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from .scene import MarkerSpec, Vec3

_TYPES = {
    "arrow": Marker.ARROW,
    "cube": Marker.CUBE,
    "line_strip": Marker.LINE_STRIP,
    "line_list": Marker.LINE_LIST,
    "sphere_list": Marker.SPHERE_LIST,
    "text_view_facing": Marker.TEXT_VIEW_FACING,
}


def _point(p: Vec3) -> Point:
    return Point(x=p[0], y=p[1], z=p[2])


def fill_marker(
    marker: Marker,
    spec: MarkerSpec,
    stamp: Time,
    frame_id: str = "world",
    points: list[Point] | None = None,
) -> Marker:
    """Write ``spec`` into ``marker`` (ADD, or DELETE when ``spec.delete``); returns it.

    ``points``: the vertices as messages, when the caller has them already.
    """
    marker.header.stamp = stamp
    marker.header.frame_id = frame_id
    marker.ns = spec.ns
    marker.id = spec.id
    marker.type = _TYPES[spec.kind]
    if spec.delete:
        marker.action = Marker.DELETE
        return marker
    marker.action = Marker.ADD
    pose = marker.pose
    pose.position.x, pose.position.y, pose.position.z = spec.position
    q = pose.orientation
    q.x, q.y, q.z, q.w = spec.orientation
    marker.scale.x, marker.scale.y, marker.scale.z = (float(v) for v in spec.scale)
    c = marker.color
    c.r, c.g, c.b, c.a = spec.color
    marker.points = points if points is not None else [_point(p) for p in spec.points]
    marker.text = spec.text
    return marker


def to_marker_array(
    specs: Sequence[MarkerSpec], stamp: Time, frame_id: str = "world"
) -> MarkerArray:
    """A new MarkerArray of one instant."""
    return MarkerArray(markers=[fill_marker(Marker(), s, stamp, frame_id) for s in specs])


class MarkerArrayBuilder:
    """One MarkerArray message, rewritten in place for each instant (see the module docstring).

    The returned message is the builder's own: publish or serialize it before the next call.
    """

    def __init__(self, frame_id: str = "world") -> None:
        self.frame_id = frame_id
        self._msg = MarkerArray()
        self._points: dict[Vec3, Point] = {}

    def build(self, specs: Sequence[MarkerSpec], stamp: Time) -> MarkerArray:
        """The MarkerArray of ``specs`` at ``stamp``."""
        markers = list(self._msg.markers)
        while len(markers) < len(specs):
            markers.append(Marker())
        del markers[len(specs) :]
        known, seen = self._points, {}
        for i, spec in enumerate(specs):
            if spec.delete:  # nothing of the drawn marker may linger in a DELETE
                markers[i] = fill_marker(Marker(), spec, stamp, self.frame_id)
                continue
            points = []
            for p in spec.points:
                point = known.get(p) or seen.get(p) or _point(p)
                seen[p] = point
                points.append(point)
            fill_marker(markers[i], spec, stamp, self.frame_id, points)
        self._points = seen  # only the vertices of this instant are kept
        self._msg.markers = markers
        return self._msg
