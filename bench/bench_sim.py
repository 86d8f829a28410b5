"""Benchmark of the simulator (issue 7's simulator rows; issue 3's accuracy contract).

    scripts/in-env python bench/bench_sim.py [--quick]

Reuses :mod:`impact_sim.benchmark` (the functions behind ``python -m impact_sim.benchmark``):

- accuracy of the RK4 stepper (0.1 ms substeps) against DOP853 with event detection: the worst
  case over the wall models of the peak penetration, time of peak and contact duration errors;
- energy drift over 10 s of free flight without torque;
- cost of one 1 ms step (40 dynamics evaluations), free and in contact, beside the 40 ``aba``
  calls alone and beside the numpy version of the same RK4 period;
- realtime mode over 10 s (3 s with ``--quick``): achieved steps per second (the node alone, no
  controller: one state and one command slot per step) and late steps, with normal scheduling
  and with ``realtime_priority`` (SCHED_FIFO) when the machine allows it, each beside a bare
  1 kHz sleep loop at the same priority (what the scheduler alone costs on this machine);
- what ``/impact_sim/markers`` at 50 Hz with a subscribed viewer costs the realtime loop: its
  thread's CPU share beside the same loop with markers off; the same for ``/tf`` (issue 24).
"""

from __future__ import annotations

import sys

from bench_common import cli, row

STEP_TARGET_US = 150.0
RATE_TARGET = 995.0
LATE_TARGET = 0.005
FIFO_PRIORITY = 20


def _realtime_rows(seconds: float, priority: int) -> list[dict]:
    from impact_sim.benchmark import bare_loop_lateness, realtime_rate

    label = "normal scheduling" if priority == 0 else f"SCHED_FIFO {priority}"
    try:
        bare = bare_loop_lateness(seconds, priority)
    except PermissionError as exc:
        return [row(f"realtime mode, {label}", None, "", "", None, str(exc), None)]
    rt = realtime_rate(seconds, "single", priority)
    rate = rt["steps_per_second"]
    late = rt["late_fraction"]
    return [
        row(
            f"realtime mode {seconds:g} s, {label}: steps/s (SingleThreadedExecutor)",
            rate,
            "1/s",
            "",
            None,
            f">= {RATE_TARGET:g}",
            rate >= RATE_TARGET,
        ),
        row(
            f"realtime mode {seconds:g} s, {label}: late steps",
            100.0 * late,
            "%",
            "bare 1 kHz sleep loop, same priority, late ticks [%]",
            100.0 * bare["late_fraction"],
            f"<= {100 * LATE_TARGET:g} %",
            late <= LATE_TARGET,
        ),
    ]


#: CPU the markers may cost, relative to the realtime loop's own CPU without them.
MARKER_TARGET = 0.05


def _marker_rows(seconds: float, kind: str = "markers") -> list[dict]:
    """The rows of one viewer topic: ``markers`` (/impact_sim/markers) or ``tf`` (/tf)."""
    from impact_sim.benchmark import marker_overhead

    m = marker_overhead(seconds, kind=kind)
    off, on = m["off"], m["on"]
    message = {"markers": "MarkerArray", "tf": "TFMessage"}[kind]
    return [
        row(
            f"{kind} 50 Hz, viewer subscribed: loop CPU per {message} (build + publish)",
            m["cost_per_marker_us"],
            "us",
            f"loop CPU per 1 ms step, {kind} off [us]",
            off["loop_cpu_per_step_us"],
            "",
            None,
        ),
        row(
            f"{kind} 50 Hz: their CPU relative to the realtime loop's own",
            100.0 * m["loop_share"],
            "%",
            "",
            None,
            f"<= {100 * MARKER_TARGET:g} %",
            m["loop_share"] <= MARKER_TARGET,
        ),
        row(
            f"realtime mode {seconds:g} s with {kind} 50 Hz and a viewer: steps/s, late steps",
            f"{on['steps_per_second']:.1f} /s, {100 * on['late_fraction']:.1f} %",
            "",
            f"{kind} off: steps/s, late steps",
            f"{off['steps_per_second']:.1f} /s, {100 * off['late_fraction']:.1f} %",
            "",
            None,
        ),
    ]


def run(quick: bool = False) -> list[dict]:
    """Measure; return rows {figure, value, unit, floor, floor_value, target, met}."""
    from impact_dynamics import ArmModel
    from impact_sim.benchmark import accuracy, energy_drift, step_cost

    arm = ArmModel()
    acc = accuracy(arm)
    ref = "DOP853 rtol 1e-12 with events; worst case of 4 wall models, reference peak [m]"
    peak = max(abs(r["peak_relative_error"]) for r in acc)
    worst = max(acc, key=lambda r: abs(r["peak_relative_error"]))
    t_peak = max(abs(r["time_of_peak_error_ms"]) for r in acc)
    duration = max(abs(r["duration_error_ms"]) for r in acc)
    drift = energy_drift(arm, 10.0)
    cost = step_cost(arm, repeats=500 if quick else 2000)
    floor = f"{cost['evaluations_per_step']} aba calls alone"
    rows = [
        row(
            "simulator peak penetration error vs DOP853",
            peak,
            "relative",
            ref,
            worst["peak_penetration_ref_m"],
            "<= 1e-3",
            peak <= 1e-3,
        ),
        row(
            "simulator time-of-peak error vs DOP853",
            t_peak,
            "ms",
            "",
            None,
            "<= 0.05",
            t_peak <= 0.05,
        ),
        row(
            "simulator contact duration error vs DOP853",
            duration,
            "ms",
            "",
            None,
            "<= 0.05",
            duration <= 0.05,
        ),
        row(
            "simulator energy drift, 10 s free flight",
            drift,
            "relative",
            "",
            None,
            "<= 1e-6",
            drift <= 1e-6,
        ),
    ]
    for label in ("free", "contact"):
        value = cost[f"step_{label}_us"]
        rows.append(
            row(
                f"simulator cost per 1 ms step, {label}",
                value,
                "us",
                floor,
                cost["floor_aba_only_us"],
                f"<= {STEP_TARGET_US:g} us",
                value <= STEP_TARGET_US,
            )
        )
        rows.append(
            row(
                f"simulator cost per 1 ms step, {label}, numpy version (comparison)",
                cost[f"step_{label}_numpy_us"],
                "us",
                floor,
                cost["floor_aba_only_us"],
                "",
                None,
            )
        )
    seconds = 3.0 if quick else 10.0
    rows += _realtime_rows(seconds, 0)
    rows += _realtime_rows(seconds, FIFO_PRIORITY)
    rows += _marker_rows(seconds)
    rows += _marker_rows(seconds, "tf")
    return rows


if __name__ == "__main__":
    sys.exit(cli(run))
