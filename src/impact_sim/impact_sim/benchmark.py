"""Simulator benchmark: accuracy against DOP853, cost of one step, achieved real-time rate.

Run ``python -m impact_sim.benchmark [--realtime-seconds S] [--json PATH]`` inside the suite's
environment. Prints a table and writes JSON. Not part of the test suite (timings are not tests).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from impact_dynamics import ArmModel, paper

from .accuracy import reference_impact, simulated_impact
from .contact import Wall
from .reset import validate_reset
from .stepper import Stepper

PAPER_Q = np.radians(paper.TEST_Q_DEG)

CASES = (
    ("ideal spring, paper start (tip on the wall, 0.1 m/s)", 2.0, 0.1, "ideal_spring", {}),
    ("ideal spring, 2 cm free flight then 0.5 m/s impact", 2.02, 0.5, "ideal_spring", {}),
    ("kelvin_voigt D = 200 N s/m, 0.5 m/s", 2.02, 0.5, "kelvin_voigt", {"damping": 200.0}),
    (
        "hunt_crossley d = 1 s/m, 0.5 m/s",
        2.02,
        0.5,
        "hunt_crossley",
        {"hunt_crossley_damping": 1.0},
    ),
)


def accuracy(arm: ArmModel) -> list[dict]:
    """Peak, time of peak and contact duration of RK4 (0.1 ms) against DOP853 with events."""
    rows = []
    for label, wall_x, speed, model, extra in CASES:
        wall = Wall((wall_x, 0.0), (-1.0, 0.0), model=model, **extra)
        q, dq = validate_reset(arm, wall, PAPER_Q, None, speed)
        ref = reference_impact(arm, wall, q, dq)
        sim = simulated_impact(arm, wall, q, dq)
        rows.append(
            {
                "case": label,
                "peak_penetration_ref_m": ref.peak_penetration,
                "peak_relative_error": sim.peak_penetration / ref.peak_penetration - 1.0,
                "time_of_peak_error_ms": (sim.time_of_peak - ref.time_of_peak) * 1e3,
                "contact_start_error_ms": (sim.contact_start - ref.contact_start) * 1e3,
                "duration_error_ms": (sim.duration - ref.duration) * 1e3,
            }
        )
    return rows


def energy_drift(arm: ArmModel, seconds: float = 10.0) -> float:
    """Relative change of the energy over ``seconds`` of free flight, no torque (issue 3)."""
    stepper = Stepper(arm, Wall((50.0, 0.0), (-1.0, 0.0)))
    stepper.set_state(PAPER_Q, np.array([0.5, -0.3, 0.8]))
    e0 = stepper.energy()
    zero = np.zeros(arm.n)
    for _ in range(round(seconds / stepper.period)):
        stepper.step(zero)
    return abs(stepper.energy() - e0) / e0


def step_cost(arm: ArmModel, repeats: int = 2000) -> dict:
    """Median wall time [µs] of one 1 ms step (10 RK4 substeps), free and in contact.

    ``step_*_us`` is the simulator's (float) version, ``step_*_numpy_us`` the numpy version of
    the same RK4 period, and ``floor_aba_only_us`` the 40 ``aba`` calls alone.
    """
    result = {}
    for label, wall_x in (("free", 50.0), ("contact", 2.0)):
        wall = Wall((wall_x, 0.0), (-1.0, 0.0))
        for suffix, closed_form in (("", True), ("_numpy", False)):
            stepper = Stepper(arm, wall, max_penetration=1.0, closed_form=closed_form)
            q, dq = validate_reset(arm, wall, PAPER_Q, None, 0.0)
            zero = np.zeros(3)
            samples = []
            for _ in range(repeats if closed_form else repeats // 4):
                stepper.set_state(q + (1e-5 if label == "contact" else 0.0), dq)
                t0 = time.perf_counter()
                stepper.step(zero)
                samples.append(time.perf_counter() - t0)
            result[f"step_{label}{suffix}_us"] = float(np.median(samples) * 1e6)
        result["evaluations_per_step"] = 4 * stepper.n_substeps
    model, data = arm.model, arm.data
    q, dq, tau = PAPER_Q, np.zeros(3), np.zeros(3)
    n = result["evaluations_per_step"]
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            pin.aba(model, data, q, dq, tau)
        samples.append(time.perf_counter() - t0)
    result["floor_aba_only_us"] = float(np.median(samples) * 1e6)
    return result


def bare_loop_lateness(seconds: float, priority: int = 0, period: float = 1e-3) -> dict:
    """Floor of the realtime figure: a loop that only sleeps to each 1 ms deadline (no ROS).

    Counts the ticks that start more than a period after they were due, the node's definition
    of a late step, so what this machine's scheduler alone costs shows beside the node's figure.
    ``priority`` > 0 runs the loop under SCHED_FIFO, as the node's ``realtime_priority``.
    """
    import os
    import threading

    result: dict = {}

    def loop() -> None:
        if priority:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        t0 = time.monotonic()
        ticks = late = 0
        while (now := time.monotonic()) - t0 < seconds:
            due = t0 + ticks * period
            if now < due:
                time.sleep(due - now)
                continue
            late += now - due > period
            ticks += 1
        result.update(ticks=ticks, late_steps=late, late_fraction=late / max(ticks, 1))

    thread = threading.Thread(target=loop)  # its own thread: the priority ends with it
    thread.start()
    thread.join()
    return result


def realtime_rate(seconds: float, executor_name: str = "single", priority: int = 0) -> dict:
    """Run the node in realtime mode in this process for ``seconds`` of wall time.

    Args:
        executor_name: ``single`` (SingleThreadedExecutor) or ``events``
            (rclpy.experimental.EventsExecutor; its services do not answer in this rclpy).
        priority: the node's ``realtime_priority`` (SCHED_FIFO of the spinning thread, which
            is a thread of its own here so the benchmark's process keeps normal scheduling).
    """
    import threading

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from .simulator_node import SimulatorNode

    context = Context()
    rclpy.init(context=context)
    measured: dict = {}
    try:
        node = SimulatorNode(
            context=context,
            parameter_overrides=[Parameter("realtime_priority", value=priority)],
        )
        if executor_name == "events":
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor(context=context)
        else:
            executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)

        def spin() -> None:
            start_steps, start_late = node.stepper.steps, node.late_steps
            t0 = time.monotonic()
            while time.monotonic() - t0 < seconds:
                executor.spin_once(timeout_sec=0.01)
            measured["elapsed"] = time.monotonic() - t0
            measured["steps"] = node.stepper.steps - start_steps
            measured["late"] = node.late_steps - start_late

        thread = threading.Thread(target=spin)
        thread.start()
        thread.join()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    elapsed, steps, late = measured["elapsed"], measured["steps"], measured["late"]
    return {
        "executor": executor_name,
        "priority": priority,
        "seconds": elapsed,
        "steps_per_second": steps / elapsed,
        "late_steps": late,
        "late_fraction": late / max(steps, 1),
    }


#: A viewer in a process of its own: subscribes to the markers and /tf until killed.
_VIEWER = """
import rclpy
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray
rclpy.init()
node = rclpy.create_node("marker_viewer")
node.create_subscription(MarkerArray, "/impact_sim/markers", lambda _m: None, 10)
node.create_subscription(TFMessage, "/tf", lambda _m: None, 100)
rclpy.spin(node)
"""

#: The simulator's viewer topics a benchmark can switch: kind → (rate parameter, publisher,
#: timer, published counter, timer callback) attribute names of its ``viewer``
#: (:class:`impact_sim.viewer_topics.ViewerTopics`).
VIEWER_TOPICS: dict[str, tuple[str, str, str, str, str]] = {
    "markers": ("marker_rate", "marker_publisher", "marker_timer", "markers_published",
                "on_marker_timer"),
    "tf": ("tf_rate", "tf_publisher", "tf_timer", "tf_published", "on_tf_timer"),
}  # fmt: skip


def marker_overhead(
    seconds: float, marker_rate: float = 50.0, calls: int = 500, *, kind: str = "markers"
) -> dict:
    """What ``/impact_sim/markers`` (``kind="markers"``) or ``/tf`` (``"tf"``) costs the
    realtime loop.

    Runs the node in realtime mode for ``seconds`` twice in this process, each time with a
    viewer process subscribed: with the topic's rate 0 (the floor) and with ``marker_rate``
    [Hz] (the other viewer topic off in both). The loop's cost is the CPU time of the thread
    spinning the simulator (``time.thread_time``). After the second run the timer's callback
    is called ``calls`` more times in that thread, the viewer still matched:
    ``cost_per_marker_us`` is its CPU time per call (building and publishing one MarkerArray
    or TFMessage), free of the machine's scheduling noise.

    Returns:
        per run (``off``, ``on``): steps/s, late fraction, loop CPU per step [µs] and share of
        a core, messages published per second (``markers_per_second``);
        ``cost_per_marker_us``; ``loop_share``, the topic's CPU at ``marker_rate`` relative to
        the loop's own CPU without it.
    """
    rate_name, pub_name, timer_name, count_name, callback_name = VIEWER_TOPICS[kind]
    other_rate = next(v[0] for k, v in VIEWER_TOPICS.items() if k != kind)
    import subprocess
    import sys
    import threading

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from .simulator_node import SimulatorNode

    def run(rate: float) -> dict:
        context = Context()
        rclpy.init(context=context)
        viewer = subprocess.Popen([sys.executable, "-c", _VIEWER])
        try:
            node = SimulatorNode(
                context=context,
                parameter_overrides=[
                    Parameter(rate_name, value=max(rate, 1.0)),
                    Parameter(other_rate, value=0.0),
                ],
            )
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            measured: dict = {}

            def spin() -> None:
                deadline = time.monotonic() + 30.0
                # until the viewer matched
                while getattr(node.viewer, pub_name).get_subscription_count() == 0:
                    executor.spin_once(timeout_sec=0.01)
                    if time.monotonic() > deadline:
                        raise RuntimeError("the viewer process never subscribed")
                if rate == 0:
                    node.destroy_timer(getattr(node.viewer, timer_name))
                steps, late = node.stepper.steps, node.late_steps
                count = getattr(node.viewer, count_name)
                cpu, t0 = time.thread_time(), time.monotonic()
                while time.monotonic() - t0 < seconds:
                    executor.spin_once(timeout_sec=0.01)
                measured.update(
                    elapsed=time.monotonic() - t0,
                    cpu=time.thread_time() - cpu,
                    steps=node.stepper.steps - steps,
                    late=node.late_steps - late,
                    markers=getattr(node.viewer, count_name) - count,
                )
                if rate > 0:
                    cpu = time.thread_time()
                    callback = getattr(node.viewer, callback_name)
                    for _ in range(calls):
                        callback()
                    measured["per_call"] = (time.thread_time() - cpu) / calls

            thread = threading.Thread(target=spin)
            thread.start()
            thread.join()
            node.destroy_node()
        finally:
            viewer.kill()
            viewer.wait()
            rclpy.try_shutdown(context=context)
        steps = max(measured["steps"], 1)
        return {
            rate_name: rate,
            "steps_per_second": measured["steps"] / measured["elapsed"],
            "late_fraction": measured["late"] / steps,
            "loop_cpu_per_step_us": measured["cpu"] / steps * 1e6,
            "loop_cpu_fraction": measured["cpu"] / measured["elapsed"],
            "markers_per_second": measured["markers"] / measured["elapsed"],
            "per_call_us": measured.get("per_call", 0.0) * 1e6,
        }

    off = run(0.0)
    on = run(marker_rate)
    cost = on["per_call_us"]
    return {
        "off": off,
        "on": on,
        "cost_per_marker_us": cost,
        "loop_share": cost * marker_rate / (off["loop_cpu_per_step_us"] * 1e3),
    }


def main(argv: list[str] | None = None) -> int:
    """Print the table and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--realtime-seconds", type=float, default=10.0)
    parser.add_argument("--executor", choices=("single", "events"), default="single")
    parser.add_argument("--priority", type=int, default=0, help="realtime_priority (SCHED_FIFO)")
    parser.add_argument("--json", type=Path, default=Path("bench-results/simulator.json"))
    args = parser.parse_args(argv)
    arm = ArmModel()
    results = {
        "accuracy": accuracy(arm),
        "energy_drift_10s": energy_drift(arm),
        "cost": step_cost(arm),
    }
    if args.realtime_seconds > 0:
        results["realtime"] = realtime_rate(args.realtime_seconds, args.executor, args.priority)
        results["bare_loop"] = bare_loop_lateness(args.realtime_seconds, args.priority)
    print("accuracy of RK4 (0.1 ms substeps) against DOP853 (rtol 1e-12) with events")
    print(
        f"{'case':58s} {'peak [m]':>11s} {'peak err':>10s} {'t_peak [ms]':>12s} {'dur [ms]':>10s}"
    )
    for row in results["accuracy"]:
        print(
            f"{row['case']:58s} {row['peak_penetration_ref_m']:11.4e} "
            f"{row['peak_relative_error']:10.2e} {row['time_of_peak_error_ms']:12.2e} "
            f"{row['duration_error_ms']:10.2e}"
        )
    print(f"energy drift over 10 s of free flight: {results['energy_drift_10s']:.2e} (relative)")
    cost = results["cost"]
    print(
        f"one 1 ms step ({cost['evaluations_per_step']} dynamics evaluations): free "
        f"{cost['step_free_us']:.1f} us, in contact {cost['step_contact_us']:.1f} us "
        f"(numpy version {cost['step_free_numpy_us']:.1f} / {cost['step_contact_numpy_us']:.1f}); "
        f"floor ({cost['evaluations_per_step']} aba calls alone) {cost['floor_aba_only_us']:.1f} us"
    )
    if "realtime" in results:
        rt = results["realtime"]
        print(
            f"realtime mode ({rt['executor']} executor) over {rt['seconds']:.1f} s: "
            f"{rt['steps_per_second']:.1f} steps/s, "
            f"{rt['late_steps']} late ({rt['late_fraction'] * 100:.2f} %), "
            f"priority {rt['priority']}"
        )
        bare = results["bare_loop"]
        print(
            f"floor: a bare 1 kHz sleep loop, same priority: {bare['late_steps']} late "
            f"({bare['late_fraction'] * 100:.2f} %)"
        )
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
