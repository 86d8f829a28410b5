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

This file builds the rows (``run``, ``run_lockstep``) and, started as a child with ``--bare``,
``--echo <kind>`` or ``--observe``, runs that node from :mod:`system_children`. The
measurements are in :mod:`system_measure`, the child-process handling in :mod:`system_procs`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bench_common import row, table
from system_children import bare_main, echo_main, observer_main
from system_lean import lean_ctrl_main, lean_sim_main
from system_measure import (
    idle_lockstep_pair,
    in_process_lockstep,
    main_job,
    node_loop,
    resident_memory,
    round_trips,
)
from system_procs import isolate, remap, self_process


def _cpu_per_step(loop: dict) -> str:
    """'simulator / controller' CPU per step [us] of a :func:`node_loop` result."""
    per_step = 1e4 / max(loop["steps_per_s"], 1e-9)  # % core -> us per step
    return f"{loop['cpu_sim_pct'] * per_step:.0f} / {loop['cpu_ctrl_pct'] * per_step:.0f}"


def _lockstep_rows(echo: dict, loop_time: float, in_process_time: float) -> list[dict]:
    """The lockstep rows: across processes (unobserved, observed) and in one process.

    Args:
        echo: the wait-set echo's round-trip figures (its ``rate`` is the cross-process floor).
        loop_time: wall time of each cross-process loop [s].
        in_process_time: wall time of each in-process loop [s].
    """
    unobserved = node_loop("lockstep", loop_time)
    lean = node_loop("lockstep", loop_time, lean=True)
    paired = node_loop("lockstep", loop_time, paired=True)
    observed = node_loop("lockstep", loop_time, observed=True)
    hot = in_process_lockstep(in_process_time, hot_loop=True)
    single = in_process_lockstep(in_process_time, hot_loop=False)
    multi = in_process_lockstep(in_process_time, hot_loop="multi_threaded")
    idle = idle_lockstep_pair(loop_time)
    return [
        row(
            "lockstep pair left alone (paused): CPU of simulator + controller",
            idle["cpu_sim_pct"] + idle["cpu_ctrl_pct"],
            "% core",
            "simulator / controller",
            f"{idle['cpu_sim_pct']:.1f} / {idle['cpu_ctrl_pct']:.1f}",
            "< 5",
            idle["cpu_sim_pct"] + idle["cpu_ctrl_pct"] < 5.0,
        ),
        row(
            "lockstep in one process under MultiThreadedExecutor(4): steps per second",
            multi["steps_per_s"],
            "1/s",
            "same nodes under rclpy's SingleThreadedExecutor",
            single["steps_per_s"],
            "informative (the hot paths are the nodes' own threads)",
            True,
        ),
        row(
            "lockstep across processes: simulated steps per wall second",
            unobserved["steps_per_s"],
            "1/s",
            "lean pair (same 4 messages one way, 2 back, same physics; system_lean)",
            lean["steps_per_s"],
            ">= 2000",
            unobserved["steps_per_s"] >= 2000,
        ),
        row(
            "lockstep, the job's pair: both nodes in one impact_container process",
            paired["steps_per_s"],
            "1/s",
            "the same nodes as two processes (row above)",
            unobserved["steps_per_s"],
            "informative (the job's default; CPU "
            f"{paired['cpu_sim_pct']:.0f} % of one core)",
            True,
        ),
        row(
            "lockstep across processes: wait-set echo (one message each way)",
            echo["rate"],
            "1/s",
            "",
            None,
            "informative (the round trip alone)",
            True,
        ),
        row(
            "lockstep across processes: CPU per step, simulator / controller",
            _cpu_per_step(unobserved),
            "us",
            "lean pair, same figures [us]",
            _cpu_per_step(lean),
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
    return round_trips(
        {"echo": ("/echo", lambda: self_process("--echo", "waitset", *remap("/echo")))}, count
    )["echo"]


def run_lockstep(quick: bool = False) -> list[dict]:
    """Only the lockstep rows, beside the echo floor measured in the same run."""
    isolate()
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
    lean = node_loop("realtime", loop_time, lean=True)
    for observed in (False, True):
        r = node_loop("realtime", loop_time, observed=observed)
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
                "lean simulator at 1 kHz, unobserved (same 4 messages and physics; system_lean)",
                lean["cpu_sim_pct"],
                "<= 40 %",
                r["cpu_sim_pct"] <= 40.0,
            ),
            row(
                f"realtime, {label}: CPU of the controller process "
                f"({10 * r['cpu_ctrl_pct'] / max(r['commands_per_s'], 1e-9) * 1e3:.0f} us per "
                "command)",
                r["cpu_ctrl_pct"],
                "% core",
                "lean controller answering it, unobserved (2 messages back; system_lean)",
                lean["cpu_ctrl_pct"],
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
    isolate()
    import rclpy

    from impact_common.processes import NodeProcess

    count = 2000 if quick else 10000
    loop_time = 3.0 if quick else 10.0
    rclpy.init()
    try:
        trips = round_trips(
            {
                "echo": ("/echo", lambda: self_process("--echo", "waitset", *remap("/echo"))),
                "echo_single": (
                    "/echo_st",
                    lambda: self_process("--echo", "single", *remap("/echo_st")),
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
        echo_ev = round_trips(
            {"events": ("/ev", lambda: self_process("--echo", "events", *remap("/ev")))},
            count // 4,
        )["events"]
        realtime_rows = _realtime_rows(echo, loop_time)
        lockstep_rows = _lockstep_rows(echo, loop_time, 2.0 if quick else 5.0)
    finally:
        rclpy.try_shutdown()
    job = main_job()
    rss = resident_memory()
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
    parser.add_argument("--echo", choices=("waitset", "single", "events"), help="run the echo node")
    parser.add_argument("--bare", action="store_true", help="run the bare node")
    parser.add_argument("--observe", action="store_true", help="run the observer node")
    parser.add_argument("--lean-sim", choices=("lockstep", "realtime"), help="the lean simulator")
    parser.add_argument("--lean-ctrl", action="store_true", help="run the lean controller")
    parser.add_argument("--lockstep", action="store_true", help="only the lockstep rows")
    parser.add_argument("--json", type=Path, default=Path("bench-results/system.json"))
    args, _ros_args = parser.parse_known_args()  # the echo takes --ros-args remappings
    if args.echo:
        return echo_main(args.echo)
    if args.bare:
        return bare_main()
    if args.observe:
        return observer_main()
    if args.lean_sim:
        return lean_sim_main(args.lean_sim)
    if args.lean_ctrl:
        return lean_ctrl_main()
    rows = run_lockstep(args.quick) if args.lockstep else run(args.quick)
    print(table(rows))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(rows, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
