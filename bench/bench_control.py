"""Benchmark of the impact controller (issue 7): each figure beside its floor, same run.

    python bench/bench_control.py [--quick]      (inside scripts/env.sh)

Rows:

- control-law compute per cycle (:meth:`ImpactControlLaw.compute`: H⁻¹, J, J_H⁺, split,
  saturation, a_x and masses) vs the raw Pinocchio calls it needs, and vs a straightforward
  numpy version of the same law built from ``impact_dynamics``' numpy functions;
- state → command latency p50/p99 and commands/s between the simulator process (realtime) and
  the controller process, measured at an observer node in this process (receive time of the
  command minus receive time of the state with the same stamp); floor: a bare rclpy echo node
  (this file with ``--echo``) answering the same states with the same QoS;
- resident memory of the controller process vs the bare echo node.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path

import numpy as np


# --- control law -----------------------------------------------------------------------------
def _straightforward_law(arm, q, dq, kd, h1, h2, limits, u):
    """The same cycle with impact_dynamics' numpy functions and a numpy saturation."""
    from impact_dynamics import (
        damping_map,
        effective_damping,
        effective_mass_free,
        effective_mass_locked,
        operational_inertia,
        scaled_damping_torque,
    )

    kin = arm.kinematics(q)
    op = operational_inertia(kin.J, kin.H_inv, damping=1e-8)
    split = scaled_damping_torque(kd, dq, kin.J, op.J_H_pinv, h1, h2)
    net, null = split.net, split.null
    alpha = min(1.0, float(np.min(limits / np.maximum(np.abs(net), 1e-300))))
    if alpha < 1.0:
        tau = alpha * net
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            hi = np.where(null > 0, (limits - net) / null, np.inf)
            lo = np.where(null < 0, (-limits - net) / null, np.inf)
        beta = float(np.clip(np.min(np.minimum(hi, lo)), 0.0, 1.0))
        tau = net + beta * null
    A = damping_map(kin.J, kin.H_inv, kd, op.J_H_pinv, h1)
    return (
        np.clip(tau, -limits, limits),
        effective_damping(A, u),
        effective_mass_free(op.M_inv, u),
        effective_mass_locked(op.M, u),
    )


def _time_per_call(fn, n: int) -> float:
    """Median over 5 batches of the time per call [s]."""
    batches = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        batches.append((time.perf_counter() - start) / n)
    return float(np.median(batches))


def bench_law(quick: bool) -> list[dict]:
    import pinocchio as pin

    from impact_control.law import ImpactControlLaw
    from impact_dynamics import ArmModel

    arm = ArmModel()
    law = ImpactControlLaw(arm, torque_limit=(1000.0,) * 3)
    q = np.radians([60.0, -60.0, -60.0])
    dq = [0.02, -0.06, 0.17]
    dq_np = np.array(dq)
    kd = np.array(law.kd)
    limits = np.array(law.torque_limit)
    u = np.array([1.0, 0.0])
    n = 2000 if quick else 20000
    model, data, frame = arm.model, arm.data, arm.tip_frame_id

    def raw() -> None:
        pin.computeMinverse(model, data, q)
        pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)

    t_law = _time_per_call(lambda: law.compute(q, dq), n)
    t_raw = _time_per_call(raw, n)
    t_np = _time_per_call(
        lambda: _straightforward_law(arm, q, dq_np, kd, 1.0, 1.0, limits, u), n // 4
    )
    # the two versions agree (otherwise the comparison is meaningless)
    ref = _straightforward_law(arm, q, dq_np, kd, 1.0, 1.0, limits, u)
    np.testing.assert_allclose(law.compute(q, dq).tau_command, ref[0], rtol=1e-9)
    return [
        {
            "figure": "control-law compute per cycle",
            "value": t_law * 1e6,
            "unit": "us",
            "floor": "raw Pinocchio computeMinverse + computeFrameJacobian",
            "floor_value": t_raw * 1e6,
            "target": "<= 30 us",
            "met": t_law * 1e6 <= 30.0,
        },
        {
            "figure": "speed-up of the law vs a straightforward numpy version",
            "value": t_np / t_law,
            "unit": "x",
            "floor": "numpy version per cycle [us]",
            "floor_value": t_np * 1e6,
            "target": ">= 2x",
            "met": t_np / t_law >= 2.0,
        },
    ]


# --- processes -------------------------------------------------------------------------------
def echo_main() -> int:
    """A bare rclpy echo node: answers /joint_states on /joint_commands, same QoS."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from impact_control.controller_node import INPUT_QOS, OUTPUT_QOS

    rclpy.init()
    node = Node("impact_echo")
    pub = node.create_publisher(JointState, "/joint_commands", OUTPUT_QOS)
    reply = JointState()
    reply.name = ["joint1", "joint2", "joint3"]
    reply.effort = [0.0, 0.0, 0.0]

    def on_state(msg: JointState) -> None:
        reply.header.stamp = msg.header.stamp
        pub.publish(reply)

    node.create_subscription(JointState, "/joint_states", on_state, INPUT_QOS)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def _loop_figures(responder: str, duration: float) -> dict:
    """Simulator (realtime) + responder process; latency and rates seen by this process."""
    import subprocess

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from impact_common.processes import NodeProcess

    lock = threading.Lock()
    states: dict[int, float] = {}
    commands: dict[int, float] = {}
    node = Node(f"bench_observer_{responder}")
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)

    def key(msg: JointState) -> int:
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def on_state(msg: JointState) -> None:
        with lock:
            states[key(msg)] = time.monotonic()

    def on_command(msg: JointState) -> None:
        with lock:
            commands[key(msg)] = time.monotonic()

    node.create_subscription(JointState, "/joint_states", on_state, qos)
    node.create_subscription(JointState, "/joint_commands", on_command, qos)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    if responder == "controller":
        proc = NodeProcess("impact_control", "impact_controller")
        proc.start()
        popen = proc.process
    else:
        popen = subprocess.Popen([sys.executable, __file__, "--echo"])
        proc = None
    sim = NodeProcess("impact_sim", "simulator", ["-p", "mode:=realtime"])
    try:
        deadline = time.monotonic() + 30
        while node.count_subscribers("/joint_states") < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        sim.start()
        deadline = time.monotonic() + 30
        while len(commands) < 20 and time.monotonic() < deadline:
            time.sleep(0.05)
        with lock:
            states.clear()
            commands.clear()
        start = time.monotonic()
        time.sleep(duration)
        elapsed = time.monotonic() - start
        with lock:
            s, c = dict(states), dict(commands)
        rss = _rss_kb(popen.pid)
    finally:
        sim.stop()
        if proc is not None:
            proc.stop()
        else:
            popen.send_signal(2)
            popen.wait(10)
        stop.set()
        thread.join(5)
        node.destroy_node()
    lat = np.array([c[k] - s[k] for k in c if k in s]) * 1e3
    return {
        "commands_per_s": len(c) / elapsed,
        "states_per_s": len(s) / elapsed,
        "p50_ms": float(np.percentile(lat, 50)) if lat.size else float("nan"),
        "p99_ms": float(np.percentile(lat, 99)) if lat.size else float("nan"),
        "rss_kb": rss,
    }


def bench_processes(quick: bool) -> list[dict]:
    import rclpy

    rclpy.init()
    try:
        duration = 2.0 if quick else 10.0
        echo = _loop_figures("echo", duration)
        ctrl = _loop_figures("controller", duration)
    finally:
        rclpy.try_shutdown()
    return [
        {
            "figure": "state->command latency p50 (sim process <-> controller process)",
            "value": ctrl["p50_ms"],
            "unit": "ms",
            "floor": "bare rclpy echo node, same QoS",
            "floor_value": echo["p50_ms"],
            "target": "<= 1.25x echo",
            "met": ctrl["p50_ms"] <= 1.25 * echo["p50_ms"],
        },
        {
            "figure": "state->command latency p99",
            "value": ctrl["p99_ms"],
            "unit": "ms",
            "floor": "bare rclpy echo node",
            "floor_value": echo["p99_ms"],
            "target": "<= 1 ms",
            "met": ctrl["p99_ms"] <= 1.0,
        },
        {
            "figure": "realtime commands per second (seen by the observer)",
            "value": ctrl["commands_per_s"],
            "unit": "1/s",
            "floor": "echo node commands per second",
            "floor_value": echo["commands_per_s"],
            "target": ">= 995",
            "met": ctrl["commands_per_s"] >= 995,
        },
        {
            "figure": "controller process resident memory",
            "value": ctrl["rss_kb"] / 1024,
            "unit": "MiB",
            "floor": "bare rclpy echo node",
            "floor_value": echo["rss_kb"] / 1024,
            "target": "<= 1.5x bare node",
            "met": ctrl["rss_kb"] <= 1.5 * echo["rss_kb"],
        },
    ]


def run(quick: bool = False) -> list[dict]:
    """All rows of the controller benchmark."""
    return bench_law(quick) + bench_processes(quick)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--echo", action="store_true", help="run the bare echo node")
    parser.add_argument("--json", type=Path, default=Path("bench-results/control.json"))
    args = parser.parse_args()
    if args.echo:
        return echo_main()
    rows = run(args.quick)
    for row in rows:
        print(
            f"{row['figure']:<66} {row['value']:>10.3f} {row['unit']:<4} | floor "
            f"{row['floor_value']:>10.3f} ({row['floor']}) | target {row['target']} | "
            f"{'met' if row['met'] else 'NOT met'}"
        )
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(rows, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
