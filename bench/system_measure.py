"""The system benchmark's measurements: each returns figures, the rows are built in bench_system.

- :func:`round_trips`: state → command round trips [ms] against responder processes (the
  controller, the echo nodes), interleaved state by state, with each responder's CPU per round
  trip [µs] and resident memory [kB];
- :func:`node_loop`: simulator and controller processes in realtime or lockstep mode, rates
  [1/s] from the nodes' own counters, CPU per node [% of one core], optionally observed;
- :func:`in_process_lockstep`: both nodes in one process, HotLoop or SingleThreadedExecutor;
- :func:`main_job`: wall time [s] of the main job end to end;
- :func:`resident_memory`: VmRSS [kB] of each node process vs a bare rclpy node.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from typing import Any

import numpy as np
from system_children import N_JOINTS
from system_procs import cpu_s, rss_kb, self_process, stop, wait_until

from impact_dynamics import paper


def round_trips(responders: dict[str, tuple[str, object]], count: int) -> dict[str, dict]:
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
            ok = wait_until(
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
                cpu0 = {name: cpu_s(p.pid) for name, p in popens.items()}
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
        cpu1 = {name: cpu_s(p.pid) for name, p in popens.items()}
        rss = {name: rss_kb(p.pid) for name, p in popens.items()}
    finally:
        for popen in popens.values():
            stop(popen)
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


class _ChildProcess:
    """A child of this benchmark (``bench_system.py <args>``) with NodeProcess's start/stop."""

    def __init__(self, *args: str) -> None:
        self.args = args
        self.process: subprocess.Popen | None = None

    def start(self) -> None:
        self.process = self_process(*self.args)

    def stop(self) -> None:
        if self.process is not None:
            stop(self.process)


def node_loop(
    mode: str, duration: float, observed: bool = False, lean: bool = False, paired: bool = False
) -> dict:
    """Simulator and controller processes; rates from the nodes' own counters, CPU per node.

    Nobody in this process listens during the run: the counters (ContactState: stamp, late and
    timeout steps; ImpactControllerState: commands sent) are read at the start and at the end
    through a subscription made for the reading and destroyed after it. With ``observed``, an
    observer process (:func:`system_children.observer_main`) is subscribed to the five loop
    topics throughout. With ``lean``, the lean pair (:mod:`system_lean`: the same messages and
    physics, nothing else) instead of the suite's nodes: the floor of the same figures. With
    ``paired``, the suite's two nodes in one ``impact_container`` process (the job's pair);
    its CPU is then ``cpu_sim_pct`` and ``cpu_ctrl_pct`` is 0.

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
        cpu = {k: cpu_s(p.pid) for k, p in procs.items()}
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

    if lean:
        controller: Any = _ChildProcess("--lean-ctrl")
        sim: Any = _ChildProcess("--lean-sim", mode)
    elif paired:
        sim = _paired(mode)
        controller = None
    else:
        controller = NodeProcess(
            "impact_control", "impact_controller", ["-p", "activation:=always"]
        )
        # lockstep runs on demand: here it runs on from the start (the loop is what is measured)
        sim = NodeProcess(
            "impact_sim", "simulator", ["-p", f"mode:={mode}", "-p", "start_run_duration:=1e4"]
        )
    observer = self_process("--observe") if observed else None
    procs: dict = {}
    try:
        if controller is not None:
            controller.start()
            wait_until(lambda: node.count_subscribers("/joint_states") >= 1, 60.0)
        sim.start()
        procs = {"sim": sim.process}
        if controller is not None:
            procs["ctrl"] = controller.process
        if observer is not None:
            procs["obs"] = observer
        first(ImpactControllerState, "/impact_controller/state")  # the loop runs
        time.sleep(1.0)  # past the start-up transient
        s0 = sample()
        time.sleep(duration)
        s1 = sample()
    finally:
        sim.stop()
        if controller is not None:
            controller.stop()
        if observer is not None:
            stop(observer)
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
        "cpu_ctrl_pct": cpu.get("ctrl", 0.0),
        "cpu_obs_pct": cpu.get("obs", 0.0),
    }


def _paired(mode: str) -> Any:
    """The simulator and the controller in one ``impact_container`` process, with the
    parameters :func:`node_loop` gives them as separate processes."""
    import tempfile
    from pathlib import Path

    from impact_bringup.graph.suite import PAIRED, container_process

    overrides = {
        "impact_sim": {"mode": mode, "start_run_duration": 1e4},
        "impact_controller": {"activation": "always"},
    }
    folder = Path(tempfile.mkdtemp(prefix="bench_pair_"))
    return container_process(PAIRED, overrides, folder / "pair.params.yaml")


def idle_lockstep_pair(duration: float) -> dict:
    """A lockstep simulator and a controller process left alone (paused: no reset, no run).

    Returns:
        cpu_sim_pct, cpu_ctrl_pct [% of one core] over ``duration`` [s] after start-up.
    """
    from impact_common.processes import NodeProcess

    controller = NodeProcess("impact_control", "impact_controller")
    sim = NodeProcess("impact_sim", "simulator", ["-p", "mode:=lockstep"])
    try:
        controller.start()
        sim.start()
        time.sleep(8.0)  # imports, model loading, discovery
        procs = {"sim": sim.process.pid, "ctrl": controller.process.pid}
        cpu0 = {k: cpu_s(pid) for k, pid in procs.items()}
        time.sleep(duration)
        cpu = {k: 100.0 * (cpu_s(pid) - cpu0[k]) / duration for k, pid in procs.items()}
    finally:
        sim.stop()
        controller.stop()
    return {"cpu_sim_pct": cpu["sim"], "cpu_ctrl_pct": cpu["ctrl"]}


def in_process_lockstep(duration: float, hot_loop: bool | str) -> dict:
    """Simulator and controller nodes in one process and one executor, lockstep.

    Args:
        duration: measured wall time [s].
        hot_loop: the nodes' :class:`impact_common.hot_loop.HotLoop`; ``"multi_threaded"``:
            rclpy's MultiThreadedExecutor with 4 threads; else its SingleThreadedExecutor.

    Returns:
        steps_per_s [1/s], cpu_us_per_step (this process's CPU time per step [µs]).
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from impact_common.hot_loop import HotLoop
    from impact_control.controller_node import ImpactControllerNode
    from impact_sim.simulator_node import SimulatorNode

    controller = ImpactControllerNode(parameter_overrides=[Parameter("activation", value="always")])
    sim = SimulatorNode(
        parameter_overrides=[
            Parameter("mode", value="lockstep"),
            Parameter("start_run_duration", value=1e4),
        ]
    )
    if hot_loop == "multi_threaded":
        from rclpy.executors import MultiThreadedExecutor

        executor = MultiThreadedExecutor(num_threads=4)
    else:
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


def main_job() -> dict:
    """Wall time [s] of the main job end to end (``make run`` without --docs), set up."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="bench_main_job_") as out:
        env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
        # its own domain (Fast DDS takes ids up to 232): 101-130 beside the bench's 201-230
        env["ROS_DOMAIN_ID"] = str((int(os.environ["ROS_DOMAIN_ID"]) - 100) % 200 + 1)
        start = time.monotonic()
        done = subprocess.run(
            [sys.executable, "-m", "impact_bringup.job", "--output", out],
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        seconds = time.monotonic() - start
    if done.returncode != 0:
        print(done.stdout[-2000:], done.stderr[-2000:], file=sys.stderr)
    return {"seconds": seconds, "ok": done.returncode == 0}


def resident_memory() -> dict[str, int]:
    """VmRSS [kB] of each node process started alone and idle, and of a bare rclpy node."""
    from impact_common.processes import NodeProcess

    procs = {
        "simulator": NodeProcess(
            "impact_sim", "simulator", ["-p", "mode:=lockstep", "-p", "start_run_duration:=1e4"]
        ),
        "controller": NodeProcess("impact_control", "impact_controller"),
        "planner": NodeProcess("impact_planner", "impact_planner"),
    }
    bare = self_process("--bare")
    rss: dict[str, int] = {}
    try:
        for proc in procs.values():
            proc.start()
        time.sleep(8.0)  # imports, model loading, discovery
        rss["bare"] = rss_kb(bare.pid)
        for name, proc in procs.items():
            rss[name] = rss_kb(proc.pid) if proc.running() else 0
    finally:
        for proc in procs.values():
            proc.stop()
        stop(bare)
    return rss
