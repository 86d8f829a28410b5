"""/tf, /tf_static and the 3-D markers of the live simulator node, for every robot (issue 24).

A consumer of our own (:class:`impact_common.tf_consumer.TfTree`: numpy, no tf2) composes the
received transforms from ``world`` to the arm's tip frame; the result must be the tip of the
``/impact_sim/contact`` message of the same stamp within 1e-9 m. The frames are checked against
the URDF read with ElementTree: one transform per joint, parent → child, fixed joints on
/tf_static only. The simulator runs in realtime slowed 50 times without a controller (a
zero-torque step every 50 ms), so the arm coasts along its approach and the test costs little
CPU.
"""

from __future__ import annotations

import math
import threading
import time
import xml.etree.ElementTree as ET

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import Marker, MarkerArray

from impact_common.testing import Spinner, domain_env, wait_for
from impact_common.tf_consumer import TfTree
from impact_dynamics.model.robots import ROBOTS
from impact_interfaces.msg import ContactState
from impact_sim.simulator_node import SimulatorNode
from tf2_msgs.msg import TFMessage

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

TIMEOUT = 30.0
TF_RATE = 40.0
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def urdf_joints(path) -> dict[tuple[str, str], str]:
    """(parent link, child link) → joint type, read from the URDF file."""
    root = ET.parse(path).getroot()
    return {
        (j.find("parent").get("link"), j.find("child").get("link")): j.get("type")
        for j in root.iter("joint")
    }


class TfListener(Node):
    """Keeps every /tf, /tf_static, contact state and marker array it hears."""

    def __init__(self, context) -> None:
        super().__init__("test_tf_listener", context=context)
        self.lock = threading.Lock()
        self.tf: list[TFMessage] = []
        self.tf_static: list[TFMessage] = []
        self.contact: dict[int, ContactState] = {}
        self.markers: list[MarkerArray] = []
        self.create_subscription(TFMessage, "/tf", self._add(self.tf), RELIABLE)
        self.create_subscription(TFMessage, "/tf_static", self._add(self.tf_static), LATCHED)
        self.create_subscription(MarkerArray, "/impact_sim/markers", self._add(self.markers), 10)
        self.create_subscription(ContactState, "/impact_sim/contact", self._on_contact, RELIABLE)

    def _add(self, target: list):
        def add(msg) -> None:
            with self.lock:
                target.append(msg)

        return add

    def _on_contact(self, msg: ContactState) -> None:
        with self.lock:
            self.contact[_ns(msg.header.stamp)] = msg


@pytest.fixture
def own_domain_context(robot):
    """A private rclpy Context on a DDS domain of this case's own: a latched /tf_static of an
    earlier test's simulator (its participant not yet gone on a loaded machine) cannot reach
    this case's listener."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    offset = 20 + sorted(ROBOTS).index(robot)
    rclpy.init(context=context, domain_id=int(domain_env(offset)["ROS_DOMAIN_ID"]))
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_live_tf_composes_to_the_contact_tip(robot, own_domain_context):
    ros_context = own_domain_context
    sim = SimulatorNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("robot", value=robot),
            # realtime slowed 50x: 20 steps/s with zero torque (no controller: each step a
            # timeout step), so the arm coasts along its approach at little CPU
            Parameter("real_time_factor", value=0.02),
            Parameter("tf_rate", value=TF_RATE),
        ],
    )
    arm = sim._arm
    tip_frame = arm.model.frames[arm.tip_frame_id].name
    joints = urdf_joints(arm.urdf_path)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    with Spinner(executor):
        time.sleep(0.3)
        assert sim.viewer.tf_published == 0  # nobody subscribed: no /tf built
        listener = TfListener(ros_context)
        executor.add_node(listener)
        started = time.monotonic()
        assert wait_for(lambda: len({_ns(m.transforms[0].header.stamp) for m in listener.tf})
                        >= 5 and listener.tf_static and listener.markers, TIMEOUT)  # fmt: skip
        elapsed = time.monotonic() - started
        with listener.lock:
            tf, static = list(listener.tf), list(listener.tf_static)
            contact, markers = dict(listener.contact), list(listener.markers)
    executor.remove_node(listener)
    listener.destroy_node()
    published = sim.viewer.tf_published
    sim.destroy_node()
    # only from the viewer timer: at most tf_rate per wall second, whatever the step rate
    assert published <= TF_RATE * (elapsed + 0.5) + 2

    (latched,) = static  # once (a DDS domain of this case's own: no other test's simulator)
    static_pairs = {(t.header.frame_id, t.child_frame_id) for t in latched.transforms}
    assert static_pairs == {pair for pair, kind in joints.items() if kind == "fixed"}
    checked, tips = 0, set()
    for message in tf:
        pairs = [(t.header.frame_id, t.child_frame_id) for t in message.transforms]
        assert set(pairs) == {pair for pair, kind in joints.items() if kind != "fixed"}
        assert len(pairs) == arm.n  # every moving link, once
        stamp = _ns(message.transforms[0].header.stamp)
        assert {_ns(t.header.stamp) for t in message.transforms} == {stamp}
        tree = TfTree()
        tree.add(latched.transforms)
        tree.add(message.transforms)
        _R, tip = tree.pose(tip_frame)
        tips.add(tuple(tip))
        c = contact.get(stamp)  # reliable, depth 1000: only one sent before we matched is missing
        if c is not None:
            assert math.dist(tip, (c.tip.x, c.tip.y, c.tip.z)) < 1e-9, (robot, stamp)
            checked += 1
    assert checked >= 4
    assert len(tips) >= 2  # the arm moves along its approach

    # the 3-D scene for any arm: the wall slab's face holds the wall point, the links end at
    # the tip of the contact state of the same stamp
    # (the newest MarkerArray whose contact state has arrived: the two topics are delivered
    # independently, so the newest marker can come before its stamp's contact state)
    scenes = [{m.ns: m for m in array.markers} for array in markers]
    scenes = [sc for sc in scenes if _ns(sc["links"].header.stamp) in contact]
    assert scenes, "no MarkerArray with the contact state of its stamp"
    last = scenes[-1]
    assert last["wall"].type == Marker.CUBE and last["links"].type == Marker.LINE_LIST
    c = contact[_ns(last["links"].header.stamp)]
    end = last["links"].points[-1]
    assert math.dist((end.x, end.y, end.z), (c.tip.x, c.tip.y, c.tip.z)) < 1e-9
