"""The simulator node's topics for viewers (RViz, Foxglove), never published from the step.

``/robot_description`` (std_msgs/String, the URDF) is published once, transient local as
robot_state_publisher does. ``/impact_sim/markers`` (visualization_msgs/MarkerArray, frame
``world``: :func:`impact_sim.scene.impact_scene`, lengths [m], the force arrow
``marker_force_scale`` [m/N]) comes from a wall-clock timer at ``marker_rate`` [Hz] (0: off)
and is only built while someone subscribes; the drawn tip path keeps ``marker_path_length``
points at least :data:`PATH_RESOLUTION` apart. Planar arms only.

:class:`ViewerTopics` is a mixin of :class:`impact_sim.simulator_node.SimulatorNode`: it reads
the node's arm, stepper, guard and sim time and adds nothing to the step.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.node import Node
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from impact_common.guard import CallbackGuard
from impact_dynamics import ArmModel

from .scene import SceneStyle, impact_scene
from .scene_msgs import MarkerArrayBuilder
from .simulator_params import LATCHED_QOS
from .stepper import Stepper

#: Least tip motion [m] between two points of the drawn path.
PATH_RESOLUTION = 1e-4


class ViewerTopics(Node):
    """``/robot_description`` and the marker timer of the simulator node (a mixin).

    The node provides ``_arm``, ``_stepper``, ``guard`` and ``stamp_ns`` before calling
    :meth:`_init_viewer_topics`, and clears ``_tip_path`` on a reset.
    """

    _arm: ArmModel
    _stepper: Stepper
    guard: CallbackGuard
    stamp_ns: int

    def _init_viewer_topics(self, p: dict[str, Any]) -> None:
        """/robot_description once (latched) and the marker timer (when marker_rate > 0)."""
        self._pub_description = self.create_publisher(String, "/robot_description", LATCHED_QOS)
        self._pub_description.publish(String(data=self._arm.urdf_path.read_text()))
        # own scratch data, not the stepper's
        self._scene_arm = ArmModel(
            self._arm.urdf_path,
            tip_frame=self._arm.model.frames[self._arm.tip_frame_id].name,
            task_axes=self._arm.task_axes,
        )
        self._marker_builder = MarkerArrayBuilder()
        self._scene_style = SceneStyle(force_scale=float(p["marker_force_scale"]))
        self._tip_path: deque[tuple[float, float]] = deque(maxlen=int(p["marker_path_length"]))
        self.markers_published = 0
        if p["marker_rate"] > 0 and self._arm.m != 2:
            self.get_logger().info("markers are drawn for planar arms only: none for this arm")
        elif p["marker_rate"] > 0:
            self._pub_markers = self.create_publisher(MarkerArray, "/impact_sim/markers", 10)
            self._marker_timer = self.create_timer(
                1.0 / p["marker_rate"], self.guard.call("marker_timer", self._on_marker_timer)
            )

    def _on_marker_timer(self) -> None:
        """Publish the scene of the current state (:func:`impact_sim.scene.impact_scene`)."""
        s = self._stepper
        r = s.reading()
        path = self._tip_path
        # A tip at rest adds nothing: the path keeps its history instead of copies of one point.
        if path.maxlen and (not path or math.dist(path[-1], r.tip) > PATH_RESOLUTION):
            path.append(r.tip)
        if self._pub_markers.get_subscription_count() == 0:
            return  # nobody draws them: only the path is kept, for a viewer that joins
        wall = s.wall
        specs = impact_scene(
            self._scene_arm.link_points(s.q),
            wall.point,
            wall.normal,
            r.force,
            r.penetration,
            self._tip_path,
            time=self.stamp_ns * 1e-9,
            style=self._scene_style,
        )
        sec, nanosec = divmod(self.stamp_ns, 1_000_000_000)
        self._pub_markers.publish(self._marker_builder.build(specs, Time(sec=sec, nanosec=nanosec)))
        self.markers_published += 1
