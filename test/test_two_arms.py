"""Two arms in one graph (issue 36): the paper arm in ``/left``, a Panda in ``/right``.

Every topic and service of the suite is relative, so a namespace moves all of them, the hot
inputs included (:mod:`impact_common.hot_path` resolves them as the node does). Each arm runs
a simulator (lockstep), a controller and a planner of its own; both impact at once, and each
impact equals, to the last digit, the same arm's impact alone (an in-process rig in the root
namespace). Run as one process per node and as one ``impact_container`` of both arms' pairs;
the graph holds both sets of names and none in the root; ``/tf`` carries both arms' frames
under their ``frame_prefix``, recorded to an MCAP file that Foxglove's readers decode. A
node-scoped remap (``impact_sim:joint_commands:=...``) moves the simulator's command input.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest
import rclpy
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from impact_bringup.graph.discovery_profile import with_discovery_profile
from impact_bringup.job.recording import McapRecorder
from impact_bringup.testing import ImpactRig
from impact_common.background import Spinner, wait_for
from impact_common.domains import lease_free_domain
from impact_common.processes import NodeProcess
from impact_interfaces.msg import ContactState
from impact_interfaces.srv import RunSimulation
from tf2_msgs.msg import TFMessage

#: Each arm: its namespace, robot, wall (point [m], outward normal) and simulator settings.
ARMS = {
    "/left": ("paper_3r", ((2.0, 0.0), (-1.0, 0.0)), {"frame_prefix": "left/"}),
    "/right": (
        "panda",
        ((0.5, 0.0, 0.2), (0.0, 0.0, 1.0)),
        {"frame_prefix": "right/", "publish_clock": False},  # one /clock in the graph
    ),
}
#: Sim time of each impact [s] (the peak comes within 10 ms).
DURATION = 0.05
#: The names each arm's nodes serve or publish, relative to its namespace.
NAMES = (
    "joint_states",
    "joint_commands",
    "wall/wrench",
    "impact_sim/contact",
    "impact_controller/state",
    "robot_description",
)
SERVICES = ("impact_sim/reset", "impact_sim/run", "plan_impact")
#: A node-scoped remap of the simulator's command input.
REMAP = "impact_sim:joint_commands:=/arm/cmd"


def _impact(rig: ImpactRig, namespace: str) -> tuple[list[float], list[float]]:
    """Plan at the arm's wall, impact there: the plan's configuration and the penetration of
    every step [m]."""
    _, wall, _ = ARMS[namespace]
    plan = rig.plan(*wall)
    position = list(plan.configuration.position)
    impact = rig.impact(position, DURATION, wall=wall)
    assert impact.timeout_steps == 0 and len(impact.contacts) == round(DURATION * 1e3) + 1
    return position, [c.penetration for c in impact.contacts]


@pytest.fixture(scope="module")
def alone() -> dict[str, tuple[list[float], list[float]]]:
    """Each arm's impact alone: an in-process rig in the root namespace."""
    out = {}
    for namespace, (robot, _, sim) in ARMS.items():
        rig = ImpactRig("single_threaded", controller={}, simulator=sim, robot=robot)
        try:
            out[namespace] = _impact(rig, namespace)
        finally:
            rig.close()
    return out


def _both_at_once(rigs: dict[str, ImpactRig]) -> dict[str, tuple[list[float], list[float]]]:
    """Both arms' impacts run at the same time (one thread each)."""
    out: dict[str, tuple[list[float], list[float]]] = {}
    errors: list[BaseException] = []

    def run(namespace: str) -> None:
        try:
            out[namespace] = _impact(rigs[namespace], namespace)
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(ns,)) for ns in rigs]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120.0)
    assert not errors, errors
    return out


#: What the two-arm recording holds: topic → (MCAP type name, message class).
RECORDED = {
    "/tf": ("tf2_msgs/msg/TFMessage", TFMessage),
    **{f"{ns}/joint_states": ("sensor_msgs/msg/JointState", JointState) for ns in ARMS},
    **{
        f"{ns}/impact_sim/contact": ("impact_interfaces/msg/ContactState", ContactState)
        for ns in ARMS
    },
}


class _Recorder(Node):
    """Both arms' joint states and contacts, and /tf, kept as CDR bytes for an MCAP file."""

    def __init__(self, context: Context) -> None:
        super().__init__("two_arm_recorder", context=context)
        self.kept: list[tuple[str, bytes]] = []
        for topic, (_, msg_type) in RECORDED.items():
            self.create_subscription(
                msg_type, topic, lambda data, t=topic: self.kept.append((t, data)), 100, raw=True
            )


def _check_graph(node: Node) -> None:
    """Both arms' topics and services in their namespaces, none of them in the root."""
    want = {f"{ns}/{name}" for ns in ARMS for name in NAMES}
    want_services = {f"{ns}/{name}" for ns in ARMS for name in SERVICES}

    def complete() -> bool:
        topics = {name for name, _ in node.get_topic_names_and_types()}
        services = {name for name, _ in node.get_service_names_and_types()}
        return want <= topics and want_services <= services

    assert wait_for(complete, 30.0), sorted(n for n, _ in node.get_topic_names_and_types())
    topics = {name for name, _ in node.get_topic_names_and_types()}
    services = {name for name, _ in node.get_service_names_and_types()}
    assert not {f"/{name}" for name in NAMES} & topics  # nothing left in the root
    assert not {f"/{name}" for name in SERVICES} & services
    assert "/tf" in topics and "/clock" in topics  # global, as tf2 and sim time want


def _record_and_check_tf(context: Context, rigs: dict[str, ImpactRig], path: Path) -> None:
    """Record /tf and both arms' topics during both impacts; read the file back with the
    MCAP readers Foxglove uses: each arm's frames are there under its prefix."""
    recorder = _Recorder(context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    try:
        with Spinner(executor):
            _check_graph(recorder)
            # /tf runs while someone subscribes (the simulators look twice a second)
            assert wait_for(lambda: sum(t == "/tf" for t, _ in recorder.kept) >= 10, 30.0)
            _both_at_once(rigs)
            time.sleep(0.3)
        kept = list(recorder.kept)
    finally:
        executor.shutdown()
        recorder.destroy_node()
    with McapRecorder(path, {t: v[0] for t, v in RECORDED.items()}) as mcap:
        for i, (topic, data) in enumerate(kept):
            mcap.write(topic, data, i, i)
    frames: set[str] = set()
    channels: set[str] = set()
    with path.open("rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            channels.add(channel.topic)
            if channel.topic == "/tf":
                frames |= {ts.child_frame_id for ts in msg.transforms}
                frames |= {ts.header.frame_id for ts in msg.transforms}
    assert channels == set(RECORDED), channels
    for prefix in ("left/", "right/"):
        assert any(f.startswith(prefix) for f in frames), (prefix, sorted(frames))
    assert all(f.startswith(("left/", "right/")) for f in frames), sorted(frames)


def _call_run_by_its_full_name(context: Context) -> None:
    """``ros2 service call /left/impact_sim/run ...``: the full name answers."""
    node = Node("by_hand", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        client = node.create_client(RunSimulation, "/left/impact_sim/run")
        with Spinner(executor):
            assert client.wait_for_service(timeout_sec=20.0)
            future = client.call_async(RunSimulation.Request(until=0.0))
            assert wait_for(future.done, 20.0)
        response = future.result()
        assert response.success, response.message
    finally:
        executor.shutdown()
        node.destroy_node()


def _rigs(processes: bool | str, tmp_path: Path, domain: int | None) -> dict[str, ImpactRig]:
    """A rig per arm in its namespace, all on one domain (``domain``, or the first rig's own
    free one): one graph."""
    rigs: dict[str, ImpactRig] = {}
    try:
        for namespace, (robot, _, sim) in ARMS.items():
            rigs[namespace] = ImpactRig(
                controller={},
                simulator=sim,
                robot=robot,
                processes=processes,
                log_dir=tmp_path / namespace.strip("/"),
                namespace=namespace,
                domain=domain,
            )
            domain = rigs[namespace].domain
    except BaseException:
        for rig in rigs.values():
            rig.close()
        raise
    return rigs


def test_two_arms_in_separate_processes(alone, tmp_path) -> None:
    """One process per node (six), each arm in its namespace: both impact at once, each as
    alone, bit for bit; the graph, /tf and the recording hold both."""
    rigs = _rigs(True, tmp_path, None)
    try:
        assert _both_at_once(rigs) == alone
        _record_and_check_tf(rigs["/left"].context, rigs, tmp_path / "two_arms.mcap")
        _call_run_by_its_full_name(rigs["/left"].context)
    finally:
        for rig in rigs.values():
            rig.close()


def test_two_arms_in_one_container(alone, tmp_path) -> None:
    """Both arms' simulators and controllers in one ``impact_container`` process (nodes
    named ``/left/impact_sim`` …, parameters by full name), the planners in their own."""
    sections = {}
    for namespace, (robot, _, sim) in ARMS.items():
        sections[f"{namespace}/impact_sim"] = {
            "ros__parameters": {"robot": robot, "mode": "lockstep", "lockstep_timeout": 0.2, **sim}
        }
        sections[f"{namespace}/impact_controller"] = {"ros__parameters": {"robot": robot}}
    params = tmp_path / "two_arms.params.yaml"
    params.write_text(yaml.safe_dump(sections))
    lease = lease_free_domain()
    env = with_discovery_profile({**os.environ, "ROS_DOMAIN_ID": str(lease.domain)})
    container = NodeProcess(
        "impact_bringup",
        "impact_container",
        ["--params-file", str(params)],
        args=list(sections),
        env=env,
        log_path=tmp_path / "impact_container.log",
    )
    planners = [
        NodeProcess(
            "impact_planner",
            "impact_planner",
            ["-p", f"robot:={robot}", "-r", f"__ns:={namespace}"],
            env=env,
            log_path=tmp_path / f"planner{namespace.replace('/', '_')}.log",
        )
        for namespace, (robot, _, _) in ARMS.items()
    ]
    try:
        with container, planners[0], planners[1]:
            rigs = _rigs("external", tmp_path, lease.domain)
            try:
                assert _both_at_once(rigs) == alone
                _check_graph(rigs["/left"].probe)
            finally:
                for rig in rigs.values():
                    rig.close()
    finally:
        lease.release()
    log = (tmp_path / "impact_container.log").read_text()
    for namespace in ARMS:
        assert f"[{namespace.strip('/')}.impact_sim]: served by HotLoop" in log


def test_a_node_scoped_remap_moves_the_simulators_command_input(tmp_path) -> None:
    """``-r impact_sim:joint_commands:=/arm/cmd`` (the form launch files use): the simulator
    takes its commands on /arm/cmd (lockstep steps on each one), not on /joint_commands."""
    lease = lease_free_domain()
    env = with_discovery_profile({**os.environ, "ROS_DOMAIN_ID": str(lease.domain)})
    sim = NodeProcess(
        "impact_sim",
        "simulator",
        ["-p", "mode:=lockstep", "-p", "start_run_duration:=10.0", "-r", REMAP],
        env=env,
        log_path=tmp_path / "simulator.log",
    )
    context = Context()
    rclpy.init(context=context, domain_id=lease.domain)
    node = Node("commander", context=context)
    try:
        with sim:
            stamps: list[int] = []
            last: list[JointState] = []
            pubs = {
                name: node.create_publisher(JointState, name, 10)
                for name in ("/arm/cmd", "/joint_commands")
            }
            target = ["/joint_commands"]

            def answer(state: JointState) -> None:
                last[:] = [state]
                stamps.append(state.header.stamp.sec * 10**9 + state.header.stamp.nanosec)
                cmd = JointState(name=list(state.name), effort=[0.0] * len(state.name))
                cmd.header.stamp = state.header.stamp
                pubs[target[0]].publish(cmd)

            node.create_subscription(JointState, "/joint_states", answer, 10)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            with Spinner(executor):
                assert wait_for(lambda: node.count_publishers("/joint_states") > 0, 30.0)
                assert wait_for(lambda: pubs["/arm/cmd"].get_subscription_count() > 0, 30.0)
                # the first state (sent again each lockstep_timeout until a reader matched it)
                assert wait_for(lambda: last, 30.0), "no state came"
                time.sleep(1.0)  # answered on /joint_commands: the simulator waits
                assert len(set(stamps)) == 1, stamps[:5]
                target[0] = "/arm/cmd"
                answer(last[0])  # the waiting state's command, now on the remapped name
                assert wait_for(lambda: len(set(stamps)) >= 100, 30.0), len(set(stamps))
            executor.shutdown()
            assert pubs["/joint_commands"].get_subscription_count() == 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        lease.release()
