"""Benchmark of the node processes together (issues 7, 12): each figure beside its floor, same run.

    python bench/bench_system.py [--quick] [--lockstep]       (inside scripts/env.sh)

Every ROS figure runs in a private DDS domain (``ROS_DOMAIN_ID`` 201–230 unless set, discovery
on localhost), so other runs on the machine do not reach these nodes. The floor of the loop
figures is a raw wait-set echo (this file with ``--echo waitset``): a wait set built once,
``take_message`` and ``publish`` in a loop, answering the same JointState messages with the
same QoS — the least any Python node over rclpy can do per message. Rows:

- state → command round trip p50/p99 and CPU per round trip: a driver node in this process
  plays the simulator (wrench, then joint state, one state in flight, like lockstep) against
  the controller process and, interleaved state by state so all see the same machine load,
  the wait-set echo and an echo spun by rclpy's SingleThreadedExecutor; EventsExecutor echo
  for the executor choice;
- realtime mode (simulator + controller processes, 1 kHz), unobserved (the headline: the
  nodes' own counters read before and after, nobody subscribed in between) and with an
  observer process on the five loop topics: commands/s, zero-torque steps, CPU per node;
- lockstep across processes (unobserved and observed): steps per wall second, CPU per node;
- lockstep with simulator and controller in one process: HotLoop vs SingleThreadedExecutor;
- the main job end to end; resident memory of each node process vs a bare rclpy node.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import time
from collections.abc import Callable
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
def _serve(node, spin: Callable[[], object]) -> int:
    """A child process's main loop: ``spin()`` until Ctrl-C or shutdown, then destroy ``node``
    and shut rclpy down. Returns the exit status (0)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    try:
        spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _serve_with(node, executor) -> int:
    """:func:`_serve` with ``node`` alone in ``executor``."""
    executor.add_node(node)
    return _serve(node, executor.spin)


def bare_main() -> int:
    """A bare rclpy node that only spins (the RSS floor)."""
    import rclpy
    from rclpy.node import Node

    rclpy.init()
    node = Node("bench_bare")
    return _serve(node, lambda: rclpy.spin(node))


def _waitset_echo(node, on_state) -> None:
    """Serve ``node``'s one subscription from a raw rcl wait set built once (the floor).

    What any Python loop over rclpy must at least do per message: re-add the subscription and
    the SIGINT guard condition to the kept wait set, wait, take, call. (Private rclpy API, as
    in impact_common.hot_loop; this is the floor it is measured against.)
    """
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.signals import SignalHandlerGuardCondition

    (sub,) = node.subscriptions
    context = node.context
    sigint = SignalHandlerGuardCondition(context)
    with sub.handle, sigint.handle, context.handle:
        ws = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, context.handle)
        handle, msg_type = sub.handle, sub.msg_type
        while context.ok():
            ws.clear_entities()
            ws.add_subscription(handle)
            ws.add_guard_condition(sigint.handle)
            ws.wait(-1)
            taken = handle.take_message(msg_type, False)
            if taken is not None:
                on_state(taken[0])
    del rclpy


def echo_main(executor_name: str) -> int:
    """A bare rclpy echo node: answers /joint_states on /joint_commands with the same QoS.

    ``executor_name``: ``waitset`` (a raw wait set built once), ``single`` (rclpy's
    SingleThreadedExecutor) or ``events`` (rclpy.experimental.EventsExecutor).
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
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
    if executor_name == "waitset":
        return _serve(node, lambda: _waitset_echo(node, on_state))
    return _serve_with(
        node, EventsExecutor() if executor_name == "events" else SingleThreadedExecutor()
    )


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


def _cpu_s(pid: int) -> float:
    """CPU time [s] (user + system) used so far by process ``pid``."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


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
        name → p50_ms, p99_ms, rate (1 / mean round trip) [1/s], lost, rss_kb, cpu_us (CPU
        time of the responder process per measured round trip [µs]).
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
        cpu0: dict[str, float] = {}
        cpu1: dict[str, float] = {}
        for k in range(1, warmup + count + 1):
            if k == warmup + 1:
                cpu0 = {name: _cpu_s(p.pid) for name, p in popens.items()}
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
        cpu1 = {name: _cpu_s(p.pid) for name, p in popens.items()}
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
            "cpu_us": (
                1e6 * (cpu1[name] - cpu0[name]) / rt.size if rt.size and name in cpu0 else 0.0
            ),
        }
    return results


# --- simulator + controller processes --------------------------------------------------------
#: What a recorder or a bridge subscribes to: the loop's five topics.
OBSERVED_TOPICS = (
    ("/joint_states", "sensor_msgs.msg", "JointState"),
    ("/joint_commands", "sensor_msgs.msg", "JointState"),
    ("/wall/wrench", "geometry_msgs.msg", "WrenchStamped"),
    ("/impact_sim/contact", "impact_interfaces.msg", "ContactState"),
    ("/impact_controller/state", "impact_interfaces.msg", "ImpactControllerState"),
)


def observer_main() -> int:
    """A raw rclpy observer: subscribed to the five loop topics, SingleThreadedExecutor."""
    import importlib

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = Node("bench_observer")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    for topic, module, name in OBSERVED_TOPICS:
        msg_type = getattr(importlib.import_module(module), name)

        node.create_subscription(msg_type, topic, lambda _msg: None, qos)
    return _serve_with(node, SingleThreadedExecutor())


def _node_loop(mode: str, duration: float, observed: bool = False) -> dict:
    """Simulator and controller processes; rates from the nodes' own counters, CPU per node.

    Nobody in this process listens during the run: the counters (ContactState: stamp, late and
    timeout steps; ImpactControllerState: commands sent) are read at the start and at the end
    through a subscription made for the reading and destroyed after it. With ``observed``, an
    observer process (:func:`observer_main`) is subscribed to the five loop topics throughout.

    Returns:
        steps_per_s, commands_per_s [1/s]; timeout_pct (zero-torque steps: no fresh command,
        or lockstep_timeout), late_pct [% of steps]; cpu_sim_pct, cpu_ctrl_pct, cpu_obs_pct
        [% of one core].
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from impact_common.processes import NodeProcess
    from impact_interfaces.msg import ContactState, ImpactControllerState

    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    node = Node(f"bench_{mode}_sampler")
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def first(msg_type: type, topic: str) -> object:
        got: list = []
        sub = node.create_subscription(msg_type, topic, got.append, qos)
        deadline = time.monotonic() + 30.0
        while not got and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        node.destroy_subscription(sub)
        if not got:
            raise RuntimeError(f"{mode} loop: nothing on {topic}")
        return got[0]

    def sample() -> dict:
        wall = time.monotonic()
        cpu = {k: _cpu_s(p.pid) for k, p in procs.items()}
        contact = first(ContactState, "/impact_sim/contact")
        ctrl = first(ImpactControllerState, "/impact_controller/state")
        stamp = contact.header.stamp
        return {
            "wall": wall,
            "cpu": cpu,
            "t": stamp.sec + 1e-9 * stamp.nanosec,
            "late": contact.late_steps,
            "timeout": contact.timeout_steps,
            "sent": ctrl.commands_sent,
        }

    controller = NodeProcess("impact_control", "impact_controller", ["-p", "activation:=always"])
    sim = NodeProcess("impact_sim", "simulator", ["-p", f"mode:={mode}"])
    observer = _self_process("--observe") if observed else None
    procs: dict = {}
    try:
        controller.start()
        _wait(lambda: node.count_subscribers("/joint_states") >= 1, 60.0)
        sim.start()
        procs = {"sim": sim.process, "ctrl": controller.process}
        if observer is not None:
            procs["obs"] = observer
        first(ImpactControllerState, "/impact_controller/state")  # the loop runs
        time.sleep(1.0)  # past the start-up transient
        s0 = sample()
        time.sleep(duration)
        s1 = sample()
    finally:
        sim.stop()
        controller.stop()
        if observer is not None:
            _stop(observer)
        executor.shutdown()
        node.destroy_node()
    wall = s1["wall"] - s0["wall"]
    steps = round((s1["t"] - s0["t"]) * 1e3)
    cpu = {k: 100.0 * (s1["cpu"][k] - s0["cpu"][k]) / wall for k in s0["cpu"]}
    return {
        "steps_per_s": steps / wall,
        "commands_per_s": (s1["sent"] - s0["sent"]) / wall,
        "late_pct": 100.0 * (s1["late"] - s0["late"]) / max(steps, 1),
        "timeout_pct": 100.0 * (s1["timeout"] - s0["timeout"]) / max(steps, 1),
        "cpu_sim_pct": cpu["sim"],
        "cpu_ctrl_pct": cpu["ctrl"],
        "cpu_obs_pct": cpu.get("obs", 0.0),
    }


def _in_process_lockstep(duration: float, hot_loop: bool) -> dict:
    """Simulator and controller nodes in one process and one executor, lockstep.

    Args:
        duration: measured wall time [s].
        hot_loop: the nodes' :class:`impact_common.hot_loop.HotLoop`; else rclpy's
            SingleThreadedExecutor.

    Returns:
        steps_per_s [1/s], cpu_us_per_step (this process's CPU time per step [µs]).
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from impact_common.hot_loop import HotLoop
    from impact_control.controller_node import ImpactControllerNode
    from impact_sim.simulator_node import SimulatorNode

    controller = ImpactControllerNode(parameter_overrides=[Parameter("activation", value="always")])
    sim = SimulatorNode(parameter_overrides=[Parameter("mode", value="lockstep")])
    executor = HotLoop() if hot_loop else SingleThreadedExecutor()
    executor.add_node(controller)
    executor.add_node(sim)
    try:
        deadline = time.monotonic() + 30.0
        while controller.commands_sent < 50 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        steps0, start, cpu0 = sim.stepper.steps, time.monotonic(), time.process_time()
        while time.monotonic() - start < duration:
            executor.spin_once(timeout_sec=0.05)
        steps = sim.stepper.steps - steps0
        return {
            "steps_per_s": steps / (time.monotonic() - start),
            "cpu_us_per_step": 1e6 * (time.process_time() - cpu0) / max(steps, 1),
        }
    finally:
        executor.shutdown()
        controller.destroy_node()
        sim.destroy_node()


def _main_job() -> dict:
    """Wall time [s] of the main job end to end (``make run`` without --docs), set up."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="bench_main_job_") as out:
        env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
        # its own domain (Fast DDS takes ids up to 232): 101-130 beside the bench's 201-230
        env["ROS_DOMAIN_ID"] = str((int(os.environ["ROS_DOMAIN_ID"]) - 100) % 200 + 1)
        start = time.monotonic()
        done = subprocess.run(
            [sys.executable, "-m", "impact_bringup.main", "--output", out],
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        seconds = time.monotonic() - start
    if done.returncode != 0:
        print(done.stdout[-2000:], done.stderr[-2000:], file=sys.stderr)
    return {"seconds": seconds, "ok": done.returncode == 0}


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
        echo: the wait-set echo's round-trip figures (its ``rate`` is the cross-process floor).
        loop_time: wall time of each cross-process loop [s].
        in_process_time: wall time of each in-process loop [s].
    """
    unobserved = _node_loop("lockstep", loop_time)
    observed = _node_loop("lockstep", loop_time, observed=True)
    hot = _in_process_lockstep(in_process_time, hot_loop=True)
    single = _in_process_lockstep(in_process_time, hot_loop=False)
    return [
        row(
            "lockstep across processes: simulated steps per wall second",
            unobserved["steps_per_s"],
            "1/s",
            "wait-set echo round trips per second (1 / mean)",
            echo["rate"],
            ">= 2000",
            unobserved["steps_per_s"] >= 2000,
        ),
        row(
            "lockstep across processes: CPU of simulator / controller",
            f"{unobserved['cpu_sim_pct']:.0f} / {unobserved['cpu_ctrl_pct']:.0f}",
            "% core",
            "wait-set echo CPU per round trip x steps/s [% core]",
            echo["cpu_us"] * unobserved["steps_per_s"] * 1e-4,
            "informative",
            True,
        ),
        row(
            "lockstep across processes, observer process on the 5 loop topics",
            observed["steps_per_s"],
            "1/s",
            "lockstep across processes, unobserved",
            unobserved["steps_per_s"],
            "informative",
            True,
        ),
        row(
            "lockstep across processes: steps taken on lockstep_timeout",
            unobserved["timeout_pct"],
            "%",
            "same, observed",
            observed["timeout_pct"],
            "informative (each costs lockstep_timeout of wall time)",
            True,
        ),
        row(
            "lockstep, simulator and controller in one process (HotLoop)",
            hot["steps_per_s"],
            "1/s",
            "same nodes under rclpy's SingleThreadedExecutor",
            single["steps_per_s"],
            ">= 4000",
            hot["steps_per_s"] >= 4000,
        ),
        row(
            "lockstep in one process: CPU per step (HotLoop)",
            hot["cpu_us_per_step"],
            "us",
            "same under SingleThreadedExecutor",
            single["cpu_us_per_step"],
            "informative",
            True,
        ),
    ]


def _echo_floor(count: int) -> dict:
    """The wait-set echo's round-trip figures alone (the floor of the cross-process lockstep)."""
    return _round_trips(
        {"echo": ("/echo", lambda: _self_process("--echo", "waitset", *_remap("/echo")))}, count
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


def _realtime_rows(echo: dict, loop_time: float) -> list[dict]:
    """Realtime mode, unobserved (the headline) and with an observer process."""
    rows = []
    for observed in (False, True):
        r = _node_loop("realtime", loop_time, observed=observed)
        label = "observer process on the 5 loop topics" if observed else "unobserved"
        rows += [
            row(
                f"realtime {loop_time:g} s, {label}: controller commands per second",
                r["commands_per_s"],
                "1/s",
                "simulator steps per second",
                r["steps_per_s"],
                ">= 990" if observed else ">= 995",
                r["commands_per_s"] >= (990 if observed else 995),
            ),
            row(
                f"realtime, {label}: zero-torque steps (no fresh command)",
                r["timeout_pct"],
                "%",
                "simulator's own late steps [%]",
                r["late_pct"],
                "<= 1 %" if observed else "<= 0.5 %",
                r["timeout_pct"] <= (1.0 if observed else 0.5),
            ),
            row(
                f"realtime, {label}: CPU of the simulator process "
                f"({10 * r['cpu_sim_pct'] / max(r['steps_per_s'], 1e-9) * 1e3:.0f} us per step)",
                r["cpu_sim_pct"],
                "% core",
                "wait-set echo CPU per round trip x 1000/s",
                echo["cpu_us"] * 0.1,
                "<= 40 %",
                r["cpu_sim_pct"] <= 40.0,
            ),
            row(
                f"realtime, {label}: CPU of the controller process "
                f"({10 * r['cpu_ctrl_pct'] / max(r['commands_per_s'], 1e-9) * 1e3:.0f} us per "
                "command)",
                r["cpu_ctrl_pct"],
                "% core",
                "wait-set echo CPU per round trip x 1000/s",
                echo["cpu_us"] * 0.1,
                "<= 30 %",
                r["cpu_ctrl_pct"] <= 30.0,
            ),
        ]
        if observed:
            rows.append(
                row(
                    "realtime: CPU of the observer process (rclpy SingleThreadedExecutor)",
                    r["cpu_obs_pct"],
                    "% core",
                    "",
                    None,
                    "informative",
                    True,
                )
            )
    return rows


def run(quick: bool = False) -> list[dict]:
    """All rows of the system benchmark (bounded: about two minutes with ``quick``)."""
    _isolate()
    import rclpy

    from impact_common.processes import NodeProcess

    count = 2000 if quick else 10000
    loop_time = 3.0 if quick else 10.0
    rclpy.init()
    try:
        trips = _round_trips(
            {
                "echo": ("/echo", lambda: _self_process("--echo", "waitset", *_remap("/echo"))),
                "echo_single": (
                    "/echo_st",
                    lambda: _self_process("--echo", "single", *_remap("/echo_st")),
                ),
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
        echo, echo_st, ctrl = trips["echo"], trips["echo_single"], trips["controller"]
        echo_ev = _round_trips(
            {"events": ("/ev", lambda: _self_process("--echo", "events", *_remap("/ev")))},
            count // 4,
        )["events"]
        realtime_rows = _realtime_rows(echo, loop_time)
        lockstep_rows = _lockstep_rows(echo, loop_time, 2.0 if quick else 5.0)
    finally:
        rclpy.try_shutdown()
    job = _main_job()
    rss = _resident_memory()
    rows = [
        row(
            "state->command round trip p50, controller process",
            ctrl["p50_ms"],
            "ms",
            "raw wait-set echo node, same messages and QoS",
            echo["p50_ms"],
            "<= 1.25x echo",
            ctrl["p50_ms"] <= 1.25 * echo["p50_ms"],
        ),
        row(
            "state->command round trip p99, controller process",
            ctrl["p99_ms"],
            "ms",
            "raw wait-set echo node",
            echo["p99_ms"],
            "<= 1 ms",
            ctrl["p99_ms"] <= 1.0,
        ),
        row(
            "CPU per round trip: controller process (HotLoop, control law)",
            ctrl["cpu_us"],
            "us",
            "raw wait-set echo node",
            echo["cpu_us"],
            "informative",
            True,
        ),
        row(
            "echo round trip p50 / p99 with rclpy SingleThreadedExecutor",
            f"{echo_st['p50_ms']:.3f} / {echo_st['p99_ms']:.3f}",
            "ms",
            "raw wait-set echo p50 / p99",
            f"{echo['p50_ms']:.3f} / {echo['p99_ms']:.3f}",
            "informative",
            True,
        ),
        row(
            "echo CPU per round trip with rclpy SingleThreadedExecutor",
            echo_st["cpu_us"],
            "us",
            "raw wait-set echo",
            echo["cpu_us"],
            "informative",
            True,
        ),
        row(
            "echo round trip p50 with EventsExecutor (executor choice)",
            echo_ev["p50_ms"],
            "ms",
            "raw wait-set echo",
            echo["p50_ms"],
            f"informative ({echo_ev['lost']} lost)",
            True,
        ),
        *realtime_rows,
        *lockstep_rows,
        row(
            "main job end to end (make run, set up)",
            job["seconds"],
            "s",
            "",
            None,
            "<= 12 s" if job["ok"] else "<= 12 s (the job FAILED)",
            job["ok"] and job["seconds"] <= 12.0,
        ),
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
    parser.add_argument(
        "--echo", choices=("waitset", "single", "events"), help="run the echo node"
    )
    parser.add_argument("--bare", action="store_true", help="run the bare node")
    parser.add_argument("--observe", action="store_true", help="run the observer node")
    parser.add_argument("--lockstep", action="store_true", help="only the lockstep rows")
    parser.add_argument("--json", type=Path, default=Path("bench-results/system.json"))
    args, _ros_args = parser.parse_known_args()  # the echo takes --ros-args remappings
    if args.echo:
        return echo_main(args.echo)
    if args.bare:
        return bare_main()
    if args.observe:
        return observer_main()
    rows = run_lockstep(args.quick) if args.lockstep else run(args.quick)
    print(table(rows))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(rows, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
