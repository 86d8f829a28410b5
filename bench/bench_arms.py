"""Benchmark of the suite for another arm (issue 16): the Franka Panda, each beside its floor.

    python bench/bench_arms.py [--quick]      (inside scripts/env.sh)

Rows:

- the controller's cycle for the Panda (:meth:`ImpactControlLaw.compute`, 7 joints, 3-D task:
  H⁻¹, J, the numpy damping cycle, saturation, indices) vs the raw Pinocchio calls it needs;
- one planner call for the Panda's table (:meth:`ImpactPlanner.plan`, searched, at
  (0.5, 0, 0.2) m, normal +z, criterion a_x) in CPU time (p50), beside the 10× longer search
  of the same planner measured in the same run, with the a_x gap between the two in the label.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from bench_common import cli, row, time_per_call


def bench_panda_law(quick: bool) -> list[dict]:
    import pinocchio as pin

    from impact_control.law import ImpactControlLaw
    from impact_dynamics.model.robots import ROBOTS, load_robot

    arm = load_robot("panda").arm
    law = ImpactControlLaw(arm, kd=ROBOTS["panda"].kd, torque_limit=arm.effort_limits.tolist())
    q = np.asarray(ROBOTS["panda"].nominal_q)
    dq = [0.1, -0.2, 0.05, 0.1, 0.3, -0.1, 0.2]
    normal = (0.0, 0.0, 1.0)
    model, data, frame = arm.model, arm.data, arm.tip_frame_id
    n = 2000 if quick else 20000

    def raw() -> None:
        pin.computeMinverse(model, data, q)
        pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)

    t_law = time_per_call(lambda: law.compute(q, dq, normal), n)
    t_raw = time_per_call(raw, n)
    return [
        row(
            "Panda control-law compute per cycle (7 joints, 3-D task)",
            t_law * 1e6,
            "us",
            "raw Pinocchio computeMinverse + computeFrameJacobian",
            t_raw * 1e6,
            "<= 60 us",
            t_law * 1e6 <= 60.0,
        )
    ]


def bench_panda_planner(quick: bool) -> list[dict]:
    """The default planner call (CPU time, p50 after a warm-up call) beside the 10× longer
    search of the same planner (10× starts, refined and polished rows, 3× iterations, another
    seed) in the same run; the label gives the a_x gap between them."""
    from impact_dynamics.model.robots import ROBOTS, load_robot
    from impact_dynamics.planning.planner import ImpactPlanner
    from impact_dynamics.planning.planner_choice import impact_planner

    loaded = load_robot("panda")
    kd, nominal = np.asarray(ROBOTS["panda"].kd), np.asarray(loaded.description.nominal_q)
    planner = impact_planner(loaded.arm, kd, nominal=nominal)
    longer = impact_planner(
        loaded.arm,
        kd,
        nominal=nominal,
        starts=10 * planner.starts,
        refine=10 * planner.refine,
        polish=10 * planner.polish,
        iterations=3 * planner.iterations,
        seed=7,
    )
    point, normal = (0.5, 0.0, 0.2), (0.0, 0.0, 1.0)

    def timed(search: ImpactPlanner, calls: int) -> tuple[float, object]:
        search.plan(point, normal)  # warm-up (imports, caches)
        times = []
        for _ in range(calls):
            start = time.process_time()
            plan = search.plan(point, normal)
            times.append(time.process_time() - start)
        return float(np.median(times)) * 1e3, plan

    value, plan = timed(planner, 3 if quick else 10)
    reference, plan_10x = timed(longer, 1 if quick else 3)
    gap = 100.0 * (plan_10x.a_x - plan.a_x) / plan_10x.a_x
    return [
        row(
            f"Panda planner call, CPU (a_x = {plan.a_x:.3f} 1/s, {gap:.4f} % below the 10x "
            f"search's {plan_10x.a_x:.3f})",
            value,
            "ms",
            "the 10x longer search (10x starts/refine/polish, 3x iterations) [ms]",
            reference,
            "<= 150 ms",
            value <= 150.0,
        )
    ]


def bench_panda_service(quick: bool) -> list[dict]:
    """The Panda's /plan_impact from a planner process at the table: the first call after the
    service appears beside the p50 of the next ones (wall time, the service included)."""
    from bench_planner import first_call_row, service_latencies

    calls = {"no_sweep": 8 if quick else 20}
    lat = service_latencies(quick, "panda", (0.5, 0.0, 0.2), (0.0, 0.0, 1.0), calls)
    p50 = float(np.percentile(lat["no_sweep"], 50))
    return [
        first_call_row("Panda", lat),
        row(
            "Panda planner call through /plan_impact, p50 (wall)",
            p50,
            "ms",
            "refused request round trip, p50 [ms]",
            float(np.percentile(lat["refused"], 50)),
            "<= 150 ms",
            p50 <= 150.0,
        ),
    ]


def run(quick: bool = False) -> list[dict]:
    """All rows of the other-arm benchmark."""
    return bench_panda_law(quick) + bench_panda_planner(quick) + bench_panda_service(quick)


if __name__ == "__main__":
    sys.exit(cli(run))
