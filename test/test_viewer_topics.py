"""What viewers and parameter tools see of running node processes (real executables, real DDS).

- ``/robot_description``: the URDF, latched (a subscriber that joins late still gets it);
- ``/impact_sim/markers``: MarkerArrays of the moving arm while the simulator runs;
- ``/tf`` and ``/tf_static`` (latched): composed by our own consumer, the tip of the contact state
  of the same stamp;
- ``describe_parameters`` (what ``ros2 param describe`` calls): ranges and constraint text
  generated from the nodes' parameter tables.
"""

from __future__ import annotations

import math
import threading

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from impact_common.processes import NodeProcess
from impact_common.testing import domain_env, wait_for
from impact_common.tf_consumer import TfTree
from impact_control.controller_params import PARAMETERS as CONTROLLER_PARAMETERS
from impact_dynamics.model.arm import default_urdf_path
from impact_interfaces.msg import ContactState
from tf2_msgs.msg import TFMessage

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

TIMEOUT = 60.0


class Viewer(Node):
    """Subscribes like RViz / Foxglove: latched description, markers."""

    def __init__(self, context) -> None:
        super().__init__("test_viewer", context=context)
        self.lock = threading.Lock()
        self.descriptions: list[String] = []
        self.arrays: list[MarkerArray] = []
        self.tf: list[TFMessage] = []
        self.tf_static: list[TFMessage] = []
        self.contact: dict[int, ContactState] = {}
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.create_subscription(String, "/robot_description", self._keep(self.descriptions),
                                 latched)  # fmt: skip
        self.create_subscription(MarkerArray, "/impact_sim/markers", self._keep(self.arrays), 10)
        self.create_subscription(TFMessage, "/tf", self._keep(self.tf), 100)
        self.create_subscription(TFMessage, "/tf_static", self._keep(self.tf_static), latched)
        self.create_subscription(ContactState, "/impact_sim/contact", self._on_contact, 1000)
        self.controller = AsyncParameterClient(self, "impact_controller")

    def _on_contact(self, msg: ContactState) -> None:
        with self.lock:
            self.contact[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = msg

    def _keep(self, target: list):
        def keep(msg) -> None:
            with self.lock:
                target.append(msg)

        return keep


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    import rclpy
    from rclpy.context import Context

    logs = tmp_path_factory.mktemp("logs")
    # a DDS domain of this module's own: no latched /tf_static of an earlier test's simulator
    # (its participant not yet gone on a loaded machine) reaches the viewer
    env = domain_env(25)
    processes = [
        NodeProcess("impact_sim", "simulator", env=env, log_path=logs / "sim.log").start(),
        NodeProcess(
            "impact_control", "impact_controller", env=env, log_path=logs / "ctrl.log"
        ).start(),
    ]
    context = Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    # The viewer joins after the simulator has published its description.
    assert wait_for(lambda: "realtime simulation" in (logs / "sim.log").read_text(), TIMEOUT)
    viewer = Viewer(context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(viewer)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=spin)
    thread.start()
    try:
        yield viewer
    finally:
        stop.set()
        thread.join()
        for process in processes:
            process.stop()
        viewer.destroy_node()
        rclpy.try_shutdown(context=context)


def test_late_viewer_gets_the_robot_description(suite):
    assert wait_for(lambda: suite.descriptions, TIMEOUT)
    assert suite.descriptions[0].data == default_urdf_path().read_text()


def test_markers_are_published_live_and_follow_the_arm(suite):
    assert wait_for(lambda: len(suite.arrays) >= 10, TIMEOUT)
    with suite.lock:
        arrays = list(suite.arrays)
    stamps = [a.markers[0].header.stamp.sec + 1e-9 * a.markers[0].header.stamp.nanosec
              for a in arrays]  # fmt: skip
    assert stamps == sorted(stamps) and stamps[-1] > stamps[0]  # sim time moves on
    last = {m.ns: m for m in arrays[-1].markers}
    assert {"links", "joints", "wall", "force", "path", "label"} <= set(last)
    assert all(m.header.frame_id == "world" for m in arrays[-1].markers)
    links = last["links"]
    assert links.type == Marker.LINE_LIST and len(links.points) == 6
    assert last["wall"].type == Marker.CUBE and last["label"].text
    # The tip (end of the last link) moves: the simulator steps the approach at 0.1 m/s.
    first_tip = next(m for m in arrays[0].markers if m.ns == "links").points[-1]
    assert math.dist((first_tip.x, first_tip.y), (links.points[-1].x, links.points[-1].y)) > 0


def test_tf_is_published_live_and_composes_to_the_contact_tip(suite):
    def stamp_ns(ts) -> int:
        return ts.header.stamp.sec * 1_000_000_000 + ts.header.stamp.nanosec

    def matched() -> list:
        with suite.lock:
            return [m for m in suite.tf if stamp_ns(m.transforms[0]) in suite.contact]

    assert wait_for(lambda: suite.tf_static and len(matched()) >= 3, TIMEOUT)
    with suite.lock:
        (static,) = suite.tf_static
        contact = dict(suite.contact)
    tree = TfTree()
    tree.add(static.transforms)
    assert {t.child_frame_id for t in static.transforms} == {"end_effector", "tip"}
    for message in matched():
        assert [t.child_frame_id for t in message.transforms] == ["link1", "link2", "link3"]
        tree.add(message.transforms)
        _R, tip = tree.pose("tip")
        c = contact[stamp_ns(message.transforms[0])]
        assert math.dist(tip, (c.tip.x, c.tip.y, c.tip.z)) < 1e-9


def _describe(viewer: Viewer, names: list[str]):
    assert viewer.controller.wait_for_services(TIMEOUT)
    for _ in range(3):  # a request sent before the reply path matched can go unanswered
        future = viewer.controller.describe_parameters(names)
        if wait_for(future.done, TIMEOUT / 3):
            return future.result().descriptors
        future.cancel()
    raise AssertionError("describe_parameters did not answer")


def test_describe_parameters_shows_ranges_from_the_table(suite):
    h1, kd, activation = _describe(suite, ["h1", "kd", "activation"])
    assert h1.type == ParameterType.PARAMETER_DOUBLE and not h1.read_only
    (rng,) = h1.floating_point_range
    assert (rng.from_value, rng.to_value) == (0.0, 1000.0)
    # The range is the one the table's checks enforce: its ends are the extreme values they
    # accept.
    spec = next(s for s in CONTROLLER_PARAMETERS if s.name == "h1")
    assert spec.validate(rng.from_value) is None and spec.validate(-1e-12) is not None
    assert spec.validate(rng.to_value) is None and spec.validate(1000.000001) is not None
    assert ">= 0" in h1.additional_constraints and "<= 1000" in h1.additional_constraints
    assert not kd.floating_point_range and "each value > 0" in kd.additional_constraints
    assert "one of: on_contact, always" in activation.additional_constraints
    assert not activation.read_only  # a run-time change starts the gate over
