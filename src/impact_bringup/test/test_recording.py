"""MCAP written from real serialized messages reads back, decoded through its own schema text."""

from __future__ import annotations

import math

from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from impact_bringup.job.recording import McapRecorder, message_definition, write_csv
from impact_interfaces.msg import ContactState, ImpactControllerState


def test_definitions_list_every_dependency_once():
    text = message_definition("impact_interfaces/msg/ImpactControllerState")
    assert text.count("MSG: std_msgs/Header") == 1
    assert text.count("MSG: builtin_interfaces/Time") == 1
    assert "MSG: geometry_msgs/Vector3" in text
    # The root definition comes first, before any dependency.
    assert text.index("float64[] tau_net") < text.index("MSG: ")
    js = message_definition("sensor_msgs/msg/JointState")
    assert "Header header" in js and "MSG: std_msgs/Header" in js


def test_round_trip_through_mcap_ros2_decoder(tmp_path):
    path = tmp_path / "rec.mcap"
    topics = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/wall/wrench": "geometry_msgs/msg/WrenchStamped",
        "/impact_sim/contact": "impact_interfaces/msg/ContactState",
        "/impact_controller/state": "impact_interfaces/msg/ImpactControllerState",
    }
    with McapRecorder(path, topics) as rec:
        for k in range(5):
            stamp = k * 1_000_000
            js = JointState(name=["joint1", "joint2", "joint3"], position=[0.1 * k, 0.2, 0.3])
            js.header.stamp.nanosec = stamp
            rec.write("/joint_states", serialize_message(js), stamp, stamp)
            wrench = WrenchStamped()
            wrench.wrench.force.x = -10.0 * k
            rec.write("/wall/wrench", serialize_message(wrench), stamp, stamp)
            contact = ContactState(in_contact=k > 0, penetration=1e-4 * k, status="ok")
            rec.write("/impact_sim/contact", serialize_message(contact), stamp, stamp)
            state = ImpactControllerState(tau_net=[1.0, 2.0, float(k)], active=True)
            rec.write("/impact_controller/state", serialize_message(state), stamp, stamp)
        rec.add_metadata("impact/x", {"h1": 1.0})
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        decoded = list(reader.iter_decoded_messages())
        summary = reader.get_summary()
    assert len(decoded) == 20
    stats = {
        c.topic: summary.statistics.channel_message_counts[cid]
        for cid, c in summary.channels.items()
    }
    assert stats == {t: 5 for t in topics}
    by_topic: dict[str, list] = {}
    for _schema, channel, message, ros_msg in decoded:
        by_topic.setdefault(channel.topic, []).append((message.log_time, ros_msg))
    assert [round(m.position[0], 9) for _, m in by_topic["/joint_states"]] == [
        round(0.1 * k, 9) for k in range(5)
    ]
    assert by_topic["/impact_sim/contact"][3][1].penetration == 1e-4 * 3
    assert list(by_topic["/impact_controller/state"][4][1].tau_net) == [1.0, 2.0, 4.0]
    assert by_topic["/wall/wrench"][2][1].wrench.force.x == -20.0


def test_csv_has_header_and_rows(tmp_path):
    path = tmp_path / "x.csv"
    n = write_csv(path, ["t", "x"], [[0.0, 1.0], [0.001, math.nan]])
    lines = path.read_text().splitlines()
    assert n == 2 and lines[0] == "t,x" and lines[2] == "0.001,nan"
