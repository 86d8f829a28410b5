"""Benchmark of the node processes together (issue 7): each figure beside its floor, same run.

    python bench/bench_system.py [--quick]       (inside scripts/env.sh)

Every ROS figure runs in a private DDS domain (``ROS_DOMAIN_ID`` 201–230 unless set, discovery
on localhost), so other runs on the machine do not reach these nodes. Rows:

- state → command round trip p50/p99: a driver node in this process plays the simulator
  (wrench, then joint state, one state in flight, like lockstep) against the controller
  process; floor: a bare rclpy echo node (this file with ``--echo``) answering the same states
  with the same QoS, running at the same time on remapped topics, the states sent to the two
  in turn so both see the same machine load. The echo is also run with
  ``rclpy.experimental.EventsExecutor`` to show what that executor would buy (the controller
  cannot use it: in this rclpy its parameter services do not answer);
- realtime mode (simulator process, 1 kHz, + controller process): commands/s, and the
  simulator's late steps and steps held without a fresh command, in per cent;
- lockstep closed loop across processes: simulated steps per wall second; floor: the echo's
  round-trip rate (1 / mean round trip);
- lockstep closed loop with simulator and controller nodes in one process and one executor;
- resident memory of each node process (simulator, controller, planner) vs a bare rclpy node.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
from bench_common import row, table

from impact_dynamics import paper

N_JOINTS = 3


def _isolate() -> None:
    """A private DDS domain on localhost for this benchmark's nodes and children."""
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(201, 230)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


# --- child processes: bare node and echo node ----------------------------------------------
def bare_main() -> int:
    """A bare rclpy node that only spins (the RSS floor)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    rclpy.init()
    node = Node("bench_bare")
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def echo_main(executor_name: str) -> int:
    """A bare rclpy echo node: answers /joint_states on /joint_commands with the same QoS."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from impact_control.controller_node import INPUT_QOS, OUTPUT_QOS

    rclpy.init()
    node = Node("bench_echo")
    pub = node.create_publisher(JointState, "/joint_commands", OUTPUT_QOS)
    reply = JointState()
    reply.name = ["joint1", "joint2", "joint3"]
    reply.effort = [0.0] * N_JOINTS

    def on_state(msg: JointState) -> None:
        reply.header.stamp = msg.header.stamp
        pub.publish(reply)

    node.create_subscription(JointState, "/joint_states", on_state, INPUT_QOS)
    executor = EventsExecutor() if executor_name == "events" else SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _remap(prefix: str) -> list[str]:
    """ROS arguments that move the echo's two topics under ``prefix``."""
    return [
        "--ros-args",
        "-r",
        f"/joint_states:={prefix}/joint_states",
        "-r",
        f"/joint_commands:={prefix}/joint_commands",
    ]


def _self_process(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, __file__, *args], start_new_session=True)


def _stop(popen: subprocess.Popen) -> None:
    for sig in (2, 15, 9):
        if popen.poll() is not None:
            return
        popen.send_signal(sig)
        try:
            popen.wait(5)
        except subprocess.TimeoutExpired:
            continue


def _rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def _wait(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return bool(predicate())


# --- round trip: a driver plays the simulator ------------------------------------------------
def _round_trips(responders: dict[str, tuple[str, object]], count: int) -> dict[str, dict]:
    """Round trips state → command against responder processes, interleaved state by state.

    Args:
        responders: name → (topic prefix, callable that starts the process and returns its
            Popen). Each responder answers ``<prefix>/joint_states`` on
            ``<prefix>/joint_commands``; the states go to them in turn, one in flight, so every
            responder is measured under the same load.
        count: measured round trips per responder (after a warm-up).

    Returns:
        name → p50_ms, p99_ms, rate (1 / mean round trip) [1/s], lost, rss_kb.
    """
    from array import array

    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    # the simulator's QoS: reliable depth-100 writers, best-effort depth-1 command reader
    out_qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE
    )
    in_qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
    )
    node = Node("bench_driver")
    answered = {name: -1 for name in responders}
    wires = {}
    for name, (prefix, _) in responders.items():

        def on_command(msg: JointState, name: str = name) -> None:
            answered[name] = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

        node.create_subscription(JointState, f"{prefix}/joint_commands", on_command, in_qos)
        wires[name] = (
            node.create_publisher(WrenchStamped, f"{prefix}/wall/wrench", out_qos),
            node.create_publisher(JointState, f"{prefix}/joint_states", out_qos),
            prefix,
        )
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    state = JointState()
    state.name = [f"joint{i + 1}" for i in range(N_JOINTS)]
    state.position = array("d", np.radians(paper.TEST_Q_DEG).tolist())
    state.velocity = array("d", [0.02, -0.06, 0.17])
    state.effort = array("d", [0.0] * N_JOINTS)
    wrench = WrenchStamped()
    wrench.header.frame_id = "world"
    wrench.wrench.force.x = 50.0  # in contact: the controller runs its whole path
    popens = {name: start() for name, (_, start) in responders.items()}
    lost = dict.fromkeys(responders, 0)
    rtts: dict[str, list[float]] = {name: [] for name in responders}
    rss = {}
    try:
        for name, (_, _, prefix) in wires.items():
            ok = _wait(
                lambda p=prefix: (
                    node.count_subscribers(f"{p}/joint_states") >= 1
                    and node.count_publishers(f"{p}/joint_commands") >= 1
                ),
                60.0,
            )
            if not ok:
                raise RuntimeError(f"responder {name} did not come up")
        time.sleep(0.5)  # discovery of the reverse direction
        warmup = max(200, count // 10)
        live = list(responders)
        for k in range(1, warmup + count + 1):
            for name in list(live):
                pub_wrench, pub_state, _ = wires[name]
                stamp_ns = k * 1_000_000
                wrench.header.stamp.sec, wrench.header.stamp.nanosec = divmod(stamp_ns, 10**9)
                state.header.stamp = wrench.header.stamp
                sent = time.perf_counter()
                pub_wrench.publish(wrench)
                pub_state.publish(state)
                deadline = sent + 0.05
                while answered[name] != stamp_ns and time.perf_counter() < deadline:
                    executor.spin_once(timeout_sec=0.01)
                if answered[name] != stamp_ns:
                    lost[name] += 1
                    if lost[name] >= 100 and len(rtts[name]) < lost[name]:
                        live.remove(name)  # a responder that does not answer
                    continue
                if k > warmup:
                    rtts[name].append(time.perf_counter() - sent)
            if not live:
                break
        rss = {name: _rss_kb(p.pid) for name, p in popens.items()}
    finally:
        for popen in popens.values():
            _stop(popen)
        executor.shutdown()
        node.destroy_node()
    results = {}
    for name in responders:
        rt = np.array(rtts[name]) * 1e3
        results[name] = {
            "p50_ms": float(np.percentile(rt, 50)) if rt.size else float("nan"),
            "p99_ms": float(np.percentile(rt, 99)) if rt.size else float("nan"),
            "rate": 1e3 / float(np.mean(rt)) if rt.size else 0.0,
            "lost": lost[name],
            "rss_kb": rss.get(name, 0),
        }
    return results


# --- simulator + controller processes --------------------------------------------------------
def _closed_loop(mode: str, duration: float) -> dict:
    """Simulator and controller processes; steps, commands and counters seen from here."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from impact_common.processes import NodeProcess
    from impact_interfaces.msg import ContactState, ImpactControllerState

    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    node = Node(f"bench_{mode}_observer")
    last: dict[str, object] = {}
    node.create_subscription(Clock, "/clock", lambda m: last.__setitem__("clock", m), qos)
    node.create_subscription(
        ContactState, "/impact_sim/contact", lambda m: last.__setitem__("contact", m), qos
    )
    node.create_subscription(
        ImpactControllerState,
        "/impact_controller/state",
        lambda m: last.__setitem__("ctrl", m),
        qos,
    )
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    controller = NodeProcess("impact_control", "impact_controller", ["-p", "activation:=always"])
    sim = NodeProcess("impact_sim", "simulator", ["-p", f"mode:={mode}"])

    def snapshot() -> tuple[float, int, int, int, int]:
        clock, contact, ctrl = last["clock"], last["contact"], last["ctrl"]
        return (
            clock.clock.sec + 1e-9 * clock.clock.nanosec,
            contact.late_steps,
            contact.timeout_steps,
            ctrl.commands_sent,
            time.monotonic(),
        )

    try:
        controller.start()
        _wait(lambda: node.count_subscribers("/joint_states") >= 1, 60.0)
        sim.start()
        if not _wait(lambda: {"clock", "contact", "ctrl"} <= last.keys(), 60.0):
            raise RuntimeError(f"{mode} loop did not close")
        time.sleep(1.0)  # past the start-up transient
        t0, late0, timeout0, sent0, w0 = snapshot()
        time.sleep(duration)
        t1, late1, timeout1, sent1, w1 = snapshot()
    finally:
        sim.stop()
        controller.stop()
        stop.set()
        thread.join(5)
        executor.shutdown()
        node.destroy_node()
    wall = w1 - w0
    steps = round((t1 - t0) * 1e3)
    return {
        "steps_per_s": steps / wall,
        "commands_per_s": (sent1 - sent0) / wall,
        "late_pct": 100.0 * (late1 - late0) / max(steps, 1),
        "timeout_pct": 100.0 * (timeout1 - timeout0) / max(steps, 1),
    }


def _lockstep_unobserved(duration: float) -> dict:
    """Lockstep simulator and controller processes with nobody else listening during the run.

    The loop's rate is read from ``/clock`` at the start and at the end only: a subscription is
    created, its first message stamped [sim s] with the wall time it arrived, and destroyed, so
    no observer shares the two cores with the loop in between (the observed variant of
    :func:`_closed_loop` subscribes to three topics at every step).
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from impact_common.processes import NodeProcess

    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    node = Node("bench_lockstep_sampler")
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def sample() -> tuple[float, float]:
        got: list[tuple[float, float]] = []
        sub = node.create_subscription(
            Clock,
            "/clock",
            lambda m: got.append((m.clock.sec + 1e-9 * m.clock.nanosec, time.monotonic())),
            qos,
        )
        deadline = time.monotonic() + 30.0
        while not got and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        node.destroy_subscription(sub)
        if not got:
            raise RuntimeError("lockstep loop did not publish /clock")
        return got[0]

    controller = NodeProcess("impact_control", "impact_controller", ["-p", "activation:=always"])
    sim = NodeProcess("impact_sim", "simulator", ["-p", "mode:=lockstep"])
    try:
        controller.start()
        _wait(lambda: node.count_subscribers("/joint_states") >= 1, 60.0)
        sim.start()
        sample()  # the loop runs
        time.sleep(1.0)  # past the start-up transient
        t0, w0 = sample()
        time.sleep(duration)
        t1, w1 = sample()
    finally:
        sim.stop()
        controller.stop()
        executor.shutdown()
        node.destroy_node()
    return {"steps_per_s": round((t1 - t0) * 1e3) / (w1 - w0)}


def _in_process_lockstep(duration: float, hot_path: bool) -> float:
    """Steps per wall second, simulator and controller nodes in one executor.

    Args:
        duration: measured wall time [s].
        hot_path: :class:`impact_sim.lockstep.HotPathExecutor` serving the loop's two
            subscriptions directly; else rclpy's SingleThreadedExecutor.
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from impact_control.controller_node import ImpactControllerNode
    from impact_sim.lockstep import HotPathExecutor
    from impact_sim.simulator_node import SimulatorNode

    controller = ImpactControllerNode(parameter_overrides=[Parameter("activation", value="always")])
    sim = SimulatorNode(parameter_overrides=[Parameter("mode", value="lockstep")])
    if hot_path:
        loop_topics = ("/joint_states", "/joint_commands")
        executor = HotPathExecutor(
            [s for n in (controller, sim) for s in n.subscriptions if s.topic_name in loop_topics]
        )
    else:
        executor = SingleThreadedExecutor()
    executor.add_node(controller)
    executor.add_node(sim)
    try:
        deadline = time.monotonic() + 30.0
        while controller.commands_sent < 50 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        steps0, start = sim.stepper.steps, time.monotonic()
        while time.monotonic() - start < duration:
            executor.spin_once(timeout_sec=0.05)
        return (sim.stepper.steps - steps0) / (time.monotonic() - start)
    finally:
        executor.shutdown()
        controller.destroy_node()
        sim.destroy_node()


def _resident_memory() -> dict[str, int]:
    """VmRSS [kB] of each node process started alone and idle, and of a bare rclpy node."""
    from impact_common.processes import NodeProcess

    procs = {
        "simulator": NodeProcess("impact_sim", "simulator", ["-p", "mode:=lockstep"]),
        "controller": NodeProcess("impact_control", "impact_controller"),
        "planner": NodeProcess("impact_planner", "impact_planner"),
    }
    bare = _self_process("--bare")
    rss: dict[str, int] = {}
    try:
        for proc in procs.values():
            proc.start()
        time.sleep(8.0)  # imports, model loading, discovery
        rss["bare"] = _rss_kb(bare.pid)
        for name, proc in procs.items():
            rss[name] = _rss_kb(proc.pid) if proc.running() else 0
    finally:
        for proc in procs.values():
            proc.stop()
        _stop(bare)
    return rss


def _lockstep_rows(echo: dict, loop_time: float, in_process_time: float) -> list[dict]:
    """The lockstep rows: across processes (unobserved, observed) and in one process.

    Args:
        echo: the echo's round-trip figures (its ``rate`` is the cross-process floor).
        loop_time: wall time of each cross-process loop [s].
        in_process_time: wall time of each in-process loop [s].
    """
    unobserved = _lockstep_unobserved(loop_time)
    lockstep = _closed_loop("lockstep", loop_time)
    hot = _in_process_lockstep(in_process_time, hot_path=True)
    single = _in_process_lockstep(in_process_time, hot_path=False)
    return [
        row(
            "lockstep across processes: simulated steps per wall second",
            unobserved["steps_per_s"],
            "1/s",
            "echo round trips per second (1 / mean)",
            echo["rate"],
            ">= 2000",
            unobserved["steps_per_s"] >= 2000,
        ),
        row(
            "lockstep across processes, observer on 3 topics every step",
            lockstep["steps_per_s"],
            "1/s",
            "lockstep across processes, unobserved",
            unobserved["steps_per_s"],
            "informative",
            True,
        ),
        row(
            "lockstep across processes: steps taken on lockstep_timeout",
            lockstep["timeout_pct"],
            "%",
            "commands per step",
            lockstep["commands_per_s"] / max(lockstep["steps_per_s"], 1e-9),
            "informative (each costs lockstep_timeout of wall time)",
            True,
        ),
        row(
            "lockstep, simulator and controller in one process (HotPathExecutor)",
            hot,
            "1/s",
            "same nodes under rclpy's SingleThreadedExecutor",
            single,
            ">= 4000",
            hot >= 4000,
        ),
    ]


def _echo_floor(count: int) -> dict:
    """The bare echo's round-trip figures alone (the floor of the cross-process lockstep)."""
    return _round_trips(
        {"echo": ("/echo", lambda: _self_process("--echo", "single", *_remap("/echo")))}, count
    )["echo"]


def run_lockstep(quick: bool = False) -> list[dict]:
    """Only the lockstep rows, beside the echo floor measured in the same run."""
    _isolate()
    import rclpy

    rclpy.init()
    try:
        echo = _echo_floor(2000 if quick else 5000)
        return _lockstep_rows(echo, 3.0 if quick else 10.0, 2.0 if quick else 5.0)
    finally:
        rclpy.try_shutdown()


def run(quick: bool = False) -> list[dict]:
    """All rows of the system benchmark (bounded: about a minute with ``quick``)."""
    _isolate()
    import rclpy

    from impact_common.processes import NodeProcess

    count = 2000 if quick else 10000
    loop_time = 3.0 if quick else 10.0
    rclpy.init()
    try:
        trips = _round_trips(
            {
                "echo": ("/echo", lambda: _self_process("--echo", "single", *_remap("/echo"))),
                "controller": (
                    "",
                    lambda: (
                        NodeProcess(
                            "impact_control", "impact_controller", ["-p", "activation:=always"]
                        )
                        .start()
                        .process
                    ),
                ),
            },
            count,
        )
        echo, ctrl = trips["echo"], trips["controller"]
        echo_ev = _round_trips(
            {"events": ("/ev", lambda: _self_process("--echo", "events", *_remap("/ev")))},
            count // 4,
        )["events"]
        realtime = _closed_loop("realtime", loop_time)
        lockstep_rows = _lockstep_rows(echo, loop_time, 2.0 if quick else 5.0)
    finally:
        rclpy.try_shutdown()
    rss = _resident_memory()
    rows = [
        row(
            "state->command round trip p50, controller process",
            ctrl["p50_ms"],
            "ms",
            "bare rclpy echo node, same QoS, SingleThreadedExecutor",
            echo["p50_ms"],
            "<= 1.25x echo",
            ctrl["p50_ms"] <= 1.25 * echo["p50_ms"],
        ),
        row(
            "state->command round trip p99, controller process",
            ctrl["p99_ms"],
            "ms",
            "bare rclpy echo node",
            echo["p99_ms"],
            "<= 1 ms",
            ctrl["p99_ms"] <= 1.0,
        ),
        row(
            "echo round trip p50 with EventsExecutor (executor choice)",
            echo_ev["p50_ms"],
            "ms",
            "echo with SingleThreadedExecutor",
            echo["p50_ms"],
            "informative",
            True,
        ),
        row(
            "echo round trip p99 with EventsExecutor (executor choice)",
            echo_ev["p99_ms"],
            "ms",
            "echo with SingleThreadedExecutor",
            echo["p99_ms"],
            "informative",
            True,
        ),
        row(
            f"realtime {loop_time:g} s: controller commands per second",
            realtime["commands_per_s"],
            "1/s",
            "simulator steps per second",
            realtime["steps_per_s"],
            ">= 995",
            realtime["commands_per_s"] >= 995,
        ),
        row(
            "realtime: steps held without a fresh command (controller late)",
            realtime["timeout_pct"],
            "%",
            "simulator's own late steps [%]",
            realtime["late_pct"],
            "<= 0.5 %",
            realtime["timeout_pct"] <= 0.5 and realtime["late_pct"] <= 0.5,
        ),
        *lockstep_rows,
    ]
    for name in ("simulator", "controller", "planner"):
        rows.append(
            row(
                f"{name} process resident memory",
                rss[name] / 1024,
                "MiB",
                "bare rclpy node",
                rss["bare"] / 1024,
                "<= 1.5x bare node",
                0 < rss[name] <= 1.5 * rss["bare"],
            )
        )
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--echo", choices=("single", "events"), help="run the echo node")
    parser.add_argument("--bare", action="store_true", help="run the bare node")
    parser.add_argument("--lockstep", action="store_true", help="only the lockstep rows")
    parser.add_argument("--json", type=Path, default=Path("bench-results/system.json"))
    args, _ros_args = parser.parse_known_args()  # the echo takes --ros-args remappings
    if args.echo:
        return echo_main(args.echo)
    if args.bare:
        return bare_main()
    rows = run_lockstep(args.quick) if args.lockstep else run(args.quick)
    print(table(rows))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(rows, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
