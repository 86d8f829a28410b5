"""What the main job records from the graph: the topics with their MCAP type names and message
classes, and the header stamp read straight from a serialized message."""

from __future__ import annotations

import struct

from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from impact_interfaces.msg import ContactState, ImpactControllerState

#: topic → (type name for MCAP, message class). The names are the suite's in the root
#: namespace; a client in a namespace subscribes to them relative to it (:func:`relative`)
#: and keeps these keys.
RECORDED_TOPICS: dict[str, tuple[str, type]] = {
    "/joint_states": ("sensor_msgs/msg/JointState", JointState),
    "/wall/wrench": ("geometry_msgs/msg/WrenchStamped", WrenchStamped),
    "/impact_sim/contact": ("impact_interfaces/msg/ContactState", ContactState),
    "/joint_commands": ("sensor_msgs/msg/JointState", JointState),
    "/impact_controller/state": (
        "impact_interfaces/msg/ImpactControllerState",
        ImpactControllerState,
    ),
}


def relative(topic: str) -> str:
    """``topic`` of :data:`RECORDED_TOPICS` relative to a node's namespace (``/joint_states``
    → ``joint_states``; the node's namespace puts it back: ``/left/joint_states``)."""
    return topic.removeprefix("/")


def cdr_header_stamp_ns(data: bytes) -> int:
    """Header stamp [ns] of a CDR-serialized message that starts with std_msgs/Header.

    CDR puts a 4-byte encapsulation header (byte 1: 0 big-, 1 little-endian) before the first
    field; the Header's stamp (int32 sec, uint32 nanosec) comes first. Reading it costs no
    deserialization on the recorder's hot path.
    """
    order = "<" if data[1] == 1 else ">"
    sec, nanosec = struct.unpack_from(order + "iI", data, 4)
    return sec * 1_000_000_000 + nanosec
