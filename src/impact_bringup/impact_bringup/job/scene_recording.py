"""The recording's 3-D scene: ``/robot_description`` once; ``/tf_static``, ``/tf`` and
``/impact_sim/markers`` per impact, for any arm.

The markers and the transforms are computed from the recorded states themselves with the
simulator's own code (:func:`impact_sim.scene.impact_scene`,
:class:`impact_sim.tf_msgs.TfMessageBuilder`), at :data:`MARKER_PERIOD_NS` of sim time, so
Foxglove's 3-D panel replays every impact at the resolution of the recording, independent of how
fast the lockstep run went in wall time (the simulator's live markers and /tf come from
wall-clock timers). Each impact window starts with a ``/tf_static`` of the fixed joints, so a
viewer that seeks to any impact has the whole tree.
"""

from __future__ import annotations

from dataclasses import dataclass

from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from impact_bringup.graph.client import ImpactWindow, RecordedMessage
from impact_bringup.job.recording import McapRecorder
from impact_dynamics import ArmModel
from impact_dynamics.model.link_frames import LinkFrames
from impact_interfaces.msg import ContactState
from impact_sim.scene import SceneStyle, impact_scene, world_vector
from impact_sim.scene_msgs import MarkerArrayBuilder
from impact_sim.tf_msgs import TfMessageBuilder

#: topic → type of the scene's channels.
SCENE_TOPICS: dict[str, str] = {
    "/robot_description": "std_msgs/msg/String",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/impact_sim/markers": "visualization_msgs/msg/MarkerArray",
}

#: Sim time between two recorded MarkerArrays (and TFMessages) [ns]: 500 Hz, every second 1 ms
#: state.
MARKER_PERIOD_NS = 2_000_000


def _time(ns: int) -> Time:
    sec, nanosec = divmod(ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def _world(v: object, axes: tuple[int, ...]) -> tuple[float, float, float]:
    """A ContactState vector in world x, y, z: its x, y[, z] are the task-space components."""
    task = (v.x, v.y, v.z)[: len(axes)]
    return world_vector(task, axes)


@dataclass
class WindowScene:
    """The scene messages of one impact window, (stamp [ns], CDR bytes) each.

    Attributes:
        tf_static: one TFMessage of the fixed joints, at the window's start.
        tf: the moving joints' TFMessages, at the instants of ``markers``.
        markers: the MarkerArrays.
    """

    tf_static: list[tuple[int, bytes]]
    tf: list[tuple[int, bytes]]
    markers: list[tuple[int, bytes]]


def window_scene(
    window: ImpactWindow,
    arm: ArmModel,
    *,
    period_ns: int = MARKER_PERIOD_NS,
    style: SceneStyle | None = None,
) -> WindowScene:
    """The /tf_static, /tf and MarkerArrays of one impact window, for any arm.

    One /tf and one MarkerArray at the window's start and then every ``period_ns`` of sim time
    (at the first state at or after each instant), and one for every state in contact (a
    contact can last less than a period at high damping), from that state's joint positions
    and the contact state of the same stamp; the path holds every tip position of the window
    up to then (1 ms apart) and the label's time is counted from the reset. Task-space vectors
    are placed on their world axes (``arm.task_axes``).
    """
    if period_ns <= 0:
        raise ValueError(f"period_ns must be > 0, got {period_ns}")
    contact = {m.stamp_ns: m.msg for m in window.messages.get("/impact_sim/contact", [])}
    axes = arm.task_axes
    builder = MarkerArrayBuilder()
    tf_builder = TfMessageBuilder(LinkFrames(arm))
    scene = WindowScene(
        tf_static=[(window.start_ns, serialize_message(tf_builder.static(_time(window.start_ns))))],
        tf=[],
        markers=[],
    )
    path: list[tuple[float, float, float]] = []
    due = window.start_ns
    for rec in window.messages.get("/joint_states", []):
        c = contact.get(rec.stamp_ns)
        if c is None:
            continue
        path.append(_world(c.tip, axes))
        if rec.stamp_ns < due and not c.normal_force > 0.0:
            continue
        due = rec.stamp_ns + period_ns
        n = _world(c.wall_normal, axes)
        specs = impact_scene(
            arm.link_points(rec.msg.position),
            _world(c.wall_point, axes),
            n,
            tuple(c.normal_force * v for v in n),
            c.penetration,
            path,
            time=(rec.stamp_ns - window.start_ns) * 1e-9,
            style=style,
        )
        stamp = _time(rec.stamp_ns)
        scene.markers.append((rec.stamp_ns, serialize_message(builder.build(specs, stamp))))
        tf = tf_builder.build(rec.msg.position, stamp)
        scene.tf.append((rec.stamp_ns, serialize_message(tf)))
    return scene


#: The recorded topics a window's scene is made from, and their types.
SCENE_INPUTS: dict[str, type] = {"/joint_states": JointState, "/impact_sim/contact": ContactState}

#: A window as plain data: topic → [(stamp [ns], CDR bytes)] of :data:`SCENE_INPUTS`.
RawWindow = dict[str, list[tuple[int, bytes]]]


def raw_window(window: ImpactWindow) -> tuple[RawWindow, int, int]:
    """What :func:`raw_window_scene` needs of ``window`` (to send it to another process):
    the CDR bytes of its joint states and contact reports, its start and end [ns]."""
    raw = {
        topic: [(m.stamp_ns, m.data) for m in window.messages.get(topic, [])]
        for topic in SCENE_INPUTS
    }
    return raw, window.start_ns, window.end_ns


def raw_window_scene(raw: RawWindow, start_ns: int, end_ns: int, arm: ArmModel) -> WindowScene:
    """:func:`window_scene` of a :func:`raw_window` (the messages decoded again)."""
    window = ImpactWindow(start_ns, end_ns)
    for topic, kind in SCENE_INPUTS.items():
        window.messages[topic] = [
            RecordedMessage(topic, data, deserialize_message(data, kind), stamp)
            for stamp, data in raw.get(topic, [])
        ]
    return window_scene(window, arm)


def write_window_scene(recorder: McapRecorder, scene: WindowScene) -> dict[str, int]:
    """Write a window's /tf_static, /tf and MarkerArrays to ``recorder``; returns the counts."""
    topics = {
        "/tf_static": scene.tf_static,
        "/tf": scene.tf,
        "/impact_sim/markers": scene.markers,
    }
    for topic, messages in topics.items():
        for stamp, data in messages:
            recorder.write(topic, data, stamp, stamp)
    return {topic: len(messages) for topic, messages in topics.items()}
