"""Benchmark of the suite for another arm (issue 16): the Franka Panda, each beside its floor.

    python bench/bench_arms.py [--quick]      (inside scripts/env.sh)

Rows:

- the controller's cycle for the Panda (:meth:`ImpactControlLaw.compute`, 7 joints, 3-D task:
  H⁻¹, J, the numpy damping cycle, saturation, indices) vs the raw Pinocchio calls it needs;
- one planner call for the Panda's table (:meth:`NullSpacePlanner.plan` at (0.5, 0, 0.2) m,
  normal +z, criterion a_x) in CPU time, vs the floor of evaluating the criterion once at
  each of its starts (the batched dynamics and indices of 1024 configurations).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from bench_common import cli, row, time_per_call


def bench_panda_law(quick: bool) -> list[dict]:
    import pinocchio as pin

    from impact_control.law import ImpactControlLaw
    from impact_dynamics.robots import ROBOTS, load_robot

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
    from impact_dynamics import ImpactConditions
    from impact_dynamics.null_space import NullSpacePlanner
    from impact_dynamics.robots import ROBOTS, load_robot

    loaded = load_robot("panda")
    planner = NullSpacePlanner.from_arm(
        loaded.arm, ROBOTS["panda"].kd, nominal=loaded.description.nominal_q
    )
    point, normal = (0.5, 0.0, 0.2), (0.0, 0.0, 1.0)
    planner.plan(point, normal)  # warm-up (imports, caches)
    calls = 3 if quick else 10
    times = []
    optima = 0
    for _ in range(calls):
        start = time.process_time()
        plan = planner.plan(point, normal)
        times.append(time.process_time() - start)
        optima = plan.local_optima
    u = np.array([0.0, 0.0, -1.0])
    q = planner._starts(planner.starts)
    conditions = ImpactConditions(h1=1.0, wall_stiffness=1e5, approach_speed=0.1)
    floors = []
    for _ in range(calls):
        start = time.process_time()
        planner.score(q, u, "a_x", conditions)
        floors.append(time.process_time() - start)
    value = float(np.median(times)) * 1e3
    return [
        row(
            f"Panda planner call, CPU (a_x = {plan.a_x:.1f} 1/s, {optima} local optima)",
            value,
            "ms",
            f"one batched evaluation of its {planner.starts + 1} starts [ms]",
            float(np.median(floors)) * 1e3,
            "<= 200 ms",
            value <= 200.0,
        )
    ]


def run(quick: bool = False) -> list[dict]:
    """All rows of the other-arm benchmark."""
    return bench_panda_law(quick) + bench_panda_planner(quick)


if __name__ == "__main__":
    sys.exit(cli(run))
