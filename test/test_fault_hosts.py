"""Across hosts: simulator and controller in two network namespaces joined by a veth pair.

Each namespace has only its loopback and one end of the veth pair (a private /30), so the two
processes see each other exactly as two machines on one link would: Fast DDS is limited to UDPv4
(its shared-memory transport would otherwise bypass the network between processes of one
kernel) and discovery has to leave the host (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET). Two ways of
discovering are checked: multicast on the link, and unicast to ROS_STATIC_PEERS with multicast
unroutable. The simulator runs in lockstep, so the loop closes only when commands come back over
the link. A probe beside the simulator measures the state -> command round trip (printed; timing
is never asserted). The namespaces get unique names and are deleted in the fixture finalizer.

Then the probe takes the simulator's place and pings the controller across the link, one state in
flight at a time, for the state -> command round trip without the simulator's step in it.

Run as a script (``python test_fault_hosts.py OUT SECONDS|ping``) this module is the probe.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

TIMEOUT = 60.0
PROBE_SECONDS = 3.0  # [s] wall time the probe records the closed loop
PINGS = 1000  # state -> command round trips measured by the probe in the simulator's place


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=False)


@dataclass
class Link:
    """Two namespaces, ``sim`` and ``ctl``, with addresses ``sim_ip`` and ``ctl_ip``."""

    sim: str
    ctl: str
    sim_ip: str
    ctl_ip: str

    def wrapper(self, ns: str) -> list[str]:
        return ["ip", "netns", "exec", ns]


def _setup_link(multicast: bool) -> Link:
    tag = f"{os.getpid() % 100000}{random.Random().randrange(1000):03d}"
    net = random.Random().randrange(256)
    link = Link(f"impf_sim_{tag}", f"impf_ctl_{tag}", f"10.213.{net}.1", f"10.213.{net}.2")
    veth_sim, veth_ctl = f"vs{tag}", f"vc{tag}"  # interface names: 15 characters at most
    steps = [
        ("netns", "add", link.sim),
        ("netns", "add", link.ctl),
        ("link", "add", veth_sim, "type", "veth", "peer", "name", veth_ctl),
        ("link", "set", veth_sim, "netns", link.sim),
        ("link", "set", veth_ctl, "netns", link.ctl),
    ]
    for ns, dev, ip in ((link.sim, veth_sim, link.sim_ip), (link.ctl, veth_ctl, link.ctl_ip)):
        steps += [
            ("-n", ns, "link", "set", "lo", "up"),
            ("-n", ns, "addr", "add", f"{ip}/30", "dev", dev),
            ("-n", ns, "link", "set", dev, "up", "multicast", "on" if multicast else "off"),
        ]
        if multicast:  # the multicast group must be routable out of the veth end
            steps.append(("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev))
    for step in steps:
        done = _ip(*step)
        if done.returncode != 0:
            _teardown(link)
            raise RuntimeError(f"ip {' '.join(step)}: {done.stderr.strip()}")
    return link


def _teardown(link: Link) -> None:
    for ns in (link.sim, link.ctl):  # deleting a namespace deletes its veth end and the pair
        _ip("netns", "delete", ns)


def _netns_unavailable() -> str | None:
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2) on this machine"
    name = f"impf_probe_{os.getpid()}"
    done = _ip("netns", "add", name)
    if done.returncode != 0:
        return f"`ip netns add` failed: {done.stderr.strip()}"
    _ip("netns", "delete", name)
    return None


@pytest.fixture(params=["multicast", "static_peers"])
def link(request) -> Iterator[tuple[Link, dict[str, dict[str, str]]]]:
    """The namespaces and each side's DDS environment; deleted after the test."""
    reason = _netns_unavailable()
    if reason:
        pytest.skip(f"network namespaces unavailable: {reason}")
    multicast = request.param == "multicast"
    made = _setup_link(multicast)
    request.addfinalizer(lambda: _teardown(made))
    base = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
    env = {"sim": dict(base), "ctl": dict(base)}
    if not multicast:
        env["sim"]["ROS_STATIC_PEERS"] = made.ctl_ip
        env["ctl"]["ROS_STATIC_PEERS"] = made.sim_ip
    return made, env


def test_simulator_and_controller_on_two_hosts_close_the_loop(link, tmp_path) -> None:
    from impact_common.processes import NodeProcess
    from impact_common.testing import wait_for

    net, env = link
    out, ping = tmp_path / "probe.json", tmp_path / "ping.json"
    sim = NodeProcess(
        "impact_sim",
        "simulator",
        ["-p", "mode:=lockstep", "-p", "lockstep_timeout:=0.05", "-p", "start_run_duration:=1e4"],
        env=env["sim"],
        log_path=tmp_path / "sim.log",
        wrapper=net.wrapper(net.sim),
    )
    controller = NodeProcess(
        "impact_control",
        "impact_controller",
        ["-p", "activation:=always"],
        env=env["ctl"],
        log_path=tmp_path / "controller.log",
        wrapper=net.wrapper(net.ctl),
    )
    probe_log = open(tmp_path / "probe.log", "wb")  # noqa: SIM115 - closed with the process
    probe = subprocess.Popen(
        [*net.wrapper(net.sim), sys.executable, __file__, str(out), str(PROBE_SECONDS)],
        env={**os.environ, **env["sim"]},
        stdout=probe_log,
        stderr=subprocess.STDOUT,
    )
    try:
        with controller:
            with sim:
                assert wait_for(lambda: probe.poll() is not None, TIMEOUT + PROBE_SECONDS + 30)
                assert sim.running() and controller.running()
            # the probe takes the simulator's place: one state in flight, its command back
            pinger = subprocess.run(
                [*net.wrapper(net.sim), sys.executable, __file__, str(ping), "ping"],
                env={**os.environ, **env["sim"]},
                capture_output=True,
                text=True,
                timeout=TIMEOUT + 30,
                check=False,
            )
    finally:
        if probe.poll() is None:
            probe.kill()
        probe.wait()
        probe_log.close()
    logs = {p.name: p.read_text()[-1500:] for p in tmp_path.glob("*.log")}
    assert probe.returncode == 0 and out.exists(), logs
    assert pinger.returncode == 0, (pinger.stdout[-1500:], pinger.stderr[-1500:])
    result = {**json.loads(out.read_text()), **json.loads(ping.read_text())}
    print(f"\nacross namespaces ({net.sim} <-> {net.ctl}): {result}")
    # lockstep: each step waits for the command of its state; a command that never crossed the
    # link would show as a step taken after lockstep_timeout with zero torque
    assert result["answered"] > 100, (result, logs)
    assert result["timeout_steps_while_recording"] <= result["answered"] // 20, result
    assert result["nonzero_torque_states"] > 100, result
    assert result["pings_answered"] >= 0.99 * PINGS, result


# --- the probe (runs in the simulator's namespace) ------------------------------------------
def probe_main(out: Path, seconds: float) -> int:
    """Record, beside the simulator, when each state and its command arrive; write stats."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from impact_interfaces.msg import ContactState

    rclpy.init()
    node = Node("fault_hosts_probe")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    states: dict[int, float] = {}
    commands: dict[int, float] = {}
    nonzero = [0]
    timeouts: list[int] = []

    def key(msg) -> int:
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def on_state(msg: JointState) -> None:
        states[key(msg)] = time.monotonic()
        nonzero[0] += any(msg.effort)

    def on_command(msg: JointState) -> None:
        commands.setdefault(key(msg), time.monotonic())

    node.create_subscription(JointState, "/joint_states", on_state, qos)
    node.create_subscription(JointState, "/joint_commands", on_command, qos)
    node.create_subscription(
        ContactState, "/impact_sim/contact", lambda m: timeouts.append(m.timeout_steps), qos
    )
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + TIMEOUT
    # the loop is closed once commands come back over the link; then record
    while len(commands) < 50 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    if len(commands) < 50:
        out.write_text(json.dumps({"error": "no commands over the link", "states": len(states)}))
        return 1
    states.clear()
    commands.clear()
    nonzero[0] = 0
    first_timeouts = timeouts[-1] if timeouts else 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    result = {
        "states": len(states),
        "answered": sum(k in commands for k in states),  # states whose command came back
        # lockstep: one step per loop (state over the link, law, command back, RK4 step)
        "steps_per_s": round(len(states) / seconds, 1),
        "timeout_steps_while_recording": (timeouts[-1] if timeouts else 0) - first_timeouts,
        "nonzero_torque_states": nonzero[0],
    }
    out.write_text(json.dumps(result))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def ping_main(out: Path, count: int = PINGS) -> int:
    """Play the simulator: publish a state, wait for its command; write round-trip stats."""
    from array import array

    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = Node("fault_hosts_ping")
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    answered = [-1]

    def on_command(msg: JointState) -> None:
        answered[0] = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    node.create_subscription(
        JointState,
        "/joint_commands",
        on_command,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),
    )
    wrench_pub = node.create_publisher(WrenchStamped, "/wall/wrench", reliable)
    state_pub = node.create_publisher(JointState, "/joint_states", reliable)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    state = JointState()
    state.name = ["joint1", "joint2", "joint3"]
    state.position = array("d", [1.0472, -1.0472, -1.0472])
    state.velocity = array("d", [0.02, -0.06, 0.17])
    wrench = WrenchStamped()
    wrench.wrench.force.x = 50.0  # in contact: the controller runs its whole path
    trips: list[float] = []
    lost = 0
    deadline = time.monotonic() + TIMEOUT
    stamp_ns = 1_000_000_000_000  # far from the simulator's stamps
    while len(trips) < count + 50 and time.monotonic() < deadline:
        stamp_ns += 1_000_000
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        wrench.header.stamp = state.header.stamp
        sent = time.perf_counter()
        wrench_pub.publish(wrench)
        state_pub.publish(state)
        while answered[0] != stamp_ns and time.perf_counter() - sent < 0.5:
            executor.spin_once(timeout_sec=0.01)
        if answered[0] == stamp_ns:
            trips.append((time.perf_counter() - sent) * 1e3)
        elif trips:  # before the first answer the link is still being discovered
            lost += 1
    trips = sorted(trips[50:])  # after a warm-up
    result = {
        "pings_answered": len(trips),
        "pings_lost": lost,
        "ping_ms_p50": round(trips[len(trips) // 2], 3) if trips else -1.0,
        "ping_ms_p99": round(trips[min(len(trips) - 1, int(0.99 * len(trips)))], 3)
        if trips
        else -1.0,
    }
    out.write_text(json.dumps(result))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    if sys.argv[2] == "ping":
        sys.exit(ping_main(Path(sys.argv[1])))
    sys.exit(probe_main(Path(sys.argv[1]), float(sys.argv[2])))
