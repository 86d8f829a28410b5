"""The recording's 3-D scene: ``/robot_description`` once and ``/impact_sim/markers`` per impact.

The markers are drawn from the recorded states themselves with the simulator's own scene
(:func:`impact_sim.scene.impact_scene`), at :data:`MARKER_PERIOD_NS` of sim time, so Foxglove's
3-D panel replays every impact at the resolution of the recording, independent of how fast the
lockstep run went in wall time (the simulator's live markers come from a wall-clock timer).
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message

from impact_bringup.client import ImpactWindow
from impact_bringup.recording import McapRecorder
from impact_dynamics import ArmModel
from impact_sim.scene import SceneStyle, impact_scene
from impact_sim.scene_msgs import MarkerArrayBuilder

#: topic → type of the scene's channels.
SCENE_TOPICS: dict[str, str] = {
    "/robot_description": "std_msgs/msg/String",
    "/impact_sim/markers": "visualization_msgs/msg/MarkerArray",
}

#: Sim time between two recorded MarkerArrays [ns]: 500 Hz, every second 1 ms state.
MARKER_PERIOD_NS = 2_000_000


def _time(ns: int) -> Time:
    sec, nanosec = divmod(ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def window_markers(
    window: ImpactWindow,
    arm: ArmModel,
    *,
    period_ns: int = MARKER_PERIOD_NS,
    style: SceneStyle | None = None,
) -> list[tuple[int, bytes]]:
    """(stamp [ns], CDR bytes) of the MarkerArrays of one impact window.

    One array at the window's start and then every ``period_ns`` of sim time (at the first
    state at or after each instant), and one for every state in contact (a contact can last
    less than a period at high damping), from that state's joint positions and the contact
    state of the same stamp; the path holds every tip position of the window up to then (1 ms apart)
    and the label's time is counted from the reset.
    """
    if period_ns <= 0:
        raise ValueError(f"period_ns must be > 0, got {period_ns}")
    contact = {m.stamp_ns: m.msg for m in window.messages.get("/impact_sim/contact", [])}
    builder = MarkerArrayBuilder()
    path: list[tuple[float, float]] = []
    out: list[tuple[int, bytes]] = []
    due = window.start_ns
    for rec in window.messages.get("/joint_states", []):
        c = contact.get(rec.stamp_ns)
        if c is None:
            continue
        path.append((c.tip.x, c.tip.y))
        if rec.stamp_ns < due and not c.normal_force > 0.0:
            continue
        due = rec.stamp_ns + period_ns
        n = (c.wall_normal.x, c.wall_normal.y)
        force = (c.normal_force * n[0], c.normal_force * n[1])
        specs = impact_scene(
            arm.link_points(rec.msg.position),
            (c.wall_point.x, c.wall_point.y),
            n,
            force,
            c.penetration,
            path,
            time=(rec.stamp_ns - window.start_ns) * 1e-9,
            style=style,
        )
        out.append((rec.stamp_ns, serialize_message(builder.build(specs, _time(rec.stamp_ns)))))
    return out


def record_window_markers(recorder: McapRecorder, window: ImpactWindow, arm: ArmModel) -> int:
    """Write the window's MarkerArrays to ``recorder``; returns how many."""
    arrays = window_markers(window, arm)
    for stamp, data in arrays:
        recorder.write("/impact_sim/markers", data, stamp, stamp)
    return len(arrays)
