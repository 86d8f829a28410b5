"""The simulator node's topics for viewers (RViz, Foxglove), never published from the step.

Names: ``robot_description`` and ``~/markers`` in the node's namespace, ``/tf`` and
``/tf_static`` global (as tf2 wants), every frame after the ``frame_prefix`` parameter.

``robot_description`` (std_msgs/String, the URDF) is published once, transient local as
robot_state_publisher does, and so is ``/tf_static`` (tf2_msgs/TFMessage: the URDF's fixed
joints, parent → child). ``/tf`` (the moving joints' transforms at the published state,
:class:`impact_dynamics.model.link_frames.LinkFrames`, stamped with its sim time) comes from a
wall-clock timer at ``tf_rate`` [Hz] (0: off), ``~/markers``
(visualization_msgs/MarkerArray, frame ``world``: :func:`impact_sim.scene.impact_scene`, lengths
[m], the force arrow ``marker_force_scale`` [m/N]) from one at ``marker_rate`` [Hz] (0: off);
each is only built while someone subscribes. The two timers only run while someone does: a
watch timer (every :data:`VIEWER_WATCH_PERIOD`) starts and stops them, so a simulator nobody
watches (a paused lockstep one above all) wakes up twice a second for its viewers, not 100
times. The drawn tip path keeps ``marker_path_length`` points at least
:data:`PATH_RESOLUTION` apart (while nobody draws them, one per watch period). Any arm:
task-space vectors are drawn on their world axes (:func:`impact_sim.scene.world_vector`).

:class:`ViewerTopics` is a part of :class:`impact_sim.simulator_node.SimulatorNode` (held, not
inherited): it is given the node, the arm, the stepper, the guard and the sim time, and adds
nothing to the step.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from impact_common.guard import CallbackGuard
from impact_dynamics import ArmModel
from impact_dynamics.model.link_frames import LinkFrames
from tf2_msgs.msg import TFMessage

from .scene import SceneStyle, impact_scene, world_vector
from .scene_msgs import MarkerArrayBuilder
from .simulator_params import LATCHED_QOS
from .stepper import Stepper
from .tf_msgs import TfMessageBuilder

#: Least tip motion [m] between two points of the drawn path.
PATH_RESOLUTION = 1e-4
#: Wall seconds between two looks at who subscribes to /tf and the markers.
VIEWER_WATCH_PERIOD = 0.5
#: ``/tf``: as tf2_ros's TransformBroadcaster offers it.
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def _time(ns: int) -> Time:
    sec, nanosec = divmod(ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


class ViewerTopics:
    """``robot_description``, ``/tf_static``, and the /tf and marker timers of a node: a part
    the simulator holds (composition: it reads the arm, the stepper and the sim time it is
    given, and adds nothing to the step).

    Args:
        node: the node whose publishers and timers these are (its namespace and guard).
        arm: the simulated arm (its URDF, tip frame and task axes; not used for maths here).
        stepper: the simulator's integrator (read only: its state and wall).
        guard: the node's callback guard (every timer runs under it).
        sim_time_ns: the sim time of the published state [ns].
        p: the simulator's parameters (``tf_rate``, ``marker_rate``, ``frame_prefix``,
            ``marker_force_scale``, ``marker_path_length``).

    Attributes:
        tf_published, markers_published: messages published so far.
        tf_publisher, tf_timer, marker_publisher, marker_timer: the topics' publishers and
            timers (None when the rate is 0), for benchmarks that switch them.
    """

    def __init__(
        self,
        node: Node,
        arm: ArmModel,
        stepper: Stepper,
        guard: CallbackGuard,
        sim_time_ns: Callable[[], int],
        p: dict[str, Any],
    ) -> None:
        """/robot_description and /tf_static once (latched); the /tf and marker timers."""
        self._arm, self._stepper, self._now = arm, stepper, sim_time_ns
        self._description = node.create_publisher(String, "robot_description", LATCHED_QOS)
        self._description.publish(String(data=arm.urdf_path.read_text()))
        # own scratch data, not the stepper's
        self._scene_arm = ArmModel(
            arm.urdf_path,
            tip_frame=arm.model.frames[arm.tip_frame_id].name,
            task_axes=arm.task_axes,
        )
        self._tf_builder = TfMessageBuilder(LinkFrames(self._scene_arm), p["frame_prefix"])
        self._tf_static = node.create_publisher(TFMessage, "/tf_static", LATCHED_QOS)
        self._tf_static.publish(self._tf_builder.static(_time(sim_time_ns())))
        self.tf_published = 0
        # (publisher, its timer) pairs the watch timer starts and stops
        self._timers: list[tuple[Any, Any]] = []
        self.tf_publisher = self.tf_timer = None
        if p["tf_rate"] > 0:
            self.tf_publisher = node.create_publisher(TFMessage, "/tf", TF_QOS)
            self.tf_timer = node.create_timer(
                1.0 / p["tf_rate"], guard.call("tf_timer", self.on_tf_timer)
            )
            self._timers.append((self.tf_publisher, self.tf_timer))
        self._marker_builder = MarkerArrayBuilder(p["frame_prefix"] + "world")
        self._scene_style = SceneStyle(force_scale=float(p["marker_force_scale"]))
        self._tip_path: deque[tuple[float, float, float]] = deque(
            maxlen=int(p["marker_path_length"])
        )
        self.markers_published = 0
        self.marker_publisher = self.marker_timer = None
        if p["marker_rate"] > 0:
            self.marker_publisher = node.create_publisher(MarkerArray, "~/markers", 10)
            self.marker_timer = node.create_timer(
                1.0 / p["marker_rate"], guard.call("marker_timer", self.on_marker_timer)
            )
            self._timers.append((self.marker_publisher, self.marker_timer))
        for _pub, timer in self._timers:
            timer.cancel()  # started by the watch when someone subscribes
        if self._timers:
            node.create_timer(VIEWER_WATCH_PERIOD, guard.call("viewer_watch", self._on_watch))

    def clear_path(self) -> None:
        """Forget the drawn tip path (a reset)."""
        self._tip_path.clear()

    def _on_watch(self) -> None:
        """Run each viewer timer only while its topic has a subscriber; keep the tip path."""
        for pub, timer in self._timers:
            watched = pub.get_subscription_count() > 0
            if watched and timer.is_canceled():
                timer.reset()
            elif not watched and not timer.is_canceled():
                timer.cancel()
        if self.marker_timer is not None and self.marker_timer.is_canceled():
            self._extend_path()

    def _extend_path(self) -> tuple[float, float, float]:
        """Add the tip to the drawn path when it moved; return it (world axes) [m]."""
        tip = world_vector(self._stepper.reading().tip, self._arm.task_axes)
        path = self._tip_path
        # A tip at rest adds nothing: the path keeps its history instead of copies of one point.
        if path.maxlen and (not path or math.dist(path[-1], tip) > PATH_RESOLUTION):
            path.append(tip)
        return tip

    def on_tf_timer(self) -> None:
        """Publish the moving joints' transforms at the published state, if anyone listens."""
        if self.tf_publisher.get_subscription_count() == 0:
            return
        self.tf_publisher.publish(self._tf_builder.build(self._stepper.q, _time(self._now())))
        self.tf_published += 1

    def on_marker_timer(self) -> None:
        """Publish the scene of the current state (:func:`impact_sim.scene.impact_scene`)."""
        s = self._stepper
        r = s.reading()
        axes = self._arm.task_axes
        self._extend_path()
        if self.marker_publisher.get_subscription_count() == 0:
            return  # nobody draws them: only the path is kept, for a viewer that joins
        wall = s.wall
        specs = impact_scene(
            self._scene_arm.link_points(s.q),
            world_vector(wall.point, axes),
            world_vector(wall.normal, axes),
            world_vector(r.force, axes),
            r.penetration,
            self._tip_path,
            time=self._now() * 1e-9,
            style=self._scene_style,
        )
        self.marker_publisher.publish(self._marker_builder.build(specs, _time(self._now())))
        self.markers_published += 1
