"""Benchmark of the impact planner: `/plan_impact` call latency beside its floors, same run.

    scripts/in-env python bench/bench_planner.py [--quick]

Rows (issue 7, "planner call latency, without and with the sweep"):

- call latency through the real service from a separately started planner process (the way a
  user's script calls it), p50 and p99, without and with the sweep;
- the round trip of a request the planner refuses at once (the service/DDS overhead alone);
- the pure search in this process (no ROS);
- the closed form (the mechanism chosen for d = 2, n = 3) beside the traced mechanism on the
  same arm, in this process: the fast path measured to pay for itself;
- the floor: a brute-force uniform grid over the same self-motion at the same accuracy
  (spacing 2e-6 rad, so every φ is within 1e-6 rad of a sample), with the same batch evaluator.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
from bench_common import cli

from impact_dynamics import ImpactConditions, paper
from impact_dynamics.planning import closed_form_search

POINT = (1.5, 0.5)
NORMAL = paper.WALL_NORMAL
KD = paper.KD
TARGET_MS = 10.0


def _percentile(samples: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(samples), q))


def _brute_force_ms(planner, accuracy: float) -> tuple[float, float]:
    """Time [ms] of a uniform grid at ``accuracy`` [rad] over both branches; its best a_x."""
    u = -np.asarray(NORMAL) / np.linalg.norm(NORMAL)
    point = np.asarray(POINT)
    conditions = ImpactConditions(h1=1.0, wall_stiffness=1e5, approach_speed=0.1)
    start = time.perf_counter()
    best = -math.inf
    for lo, hi in planner.planar.link_angle_range(point):
        phi = np.arange(lo, hi + 2 * accuracy, 2 * accuracy)
        for chunk in np.array_split(phi, max(1, phi.size // 50_000)):
            for branch in (1, -1):
                _, ind, valid = closed_form_search.evaluate(
                    planner, point, u, chunk, np.full(chunk.size, branch), conditions
                )
                if np.any(valid):
                    best = max(best, float(np.max(ind.a_x[valid])))
    return (time.perf_counter() - start) * 1e3, best


def service_latencies(
    quick: bool,
    robot: str = "paper_3r",
    point: tuple[float, ...] = POINT,
    normal: tuple[float, ...] = tuple(NORMAL),
    repeats: dict[str, int] | None = None,
) -> dict[str, list[float]]:
    """Call /plan_impact on a planner process of ``robot`` at ``point`` [m], ``normal``;
    latencies [ms] per kind of request; ``matching``: the very first call, a refused one sent
    as soon as the service appears (what DDS's first request and response between a new
    client and the service cost, no planning), and ``first``: the first plan, right after it
    (the planner's one-time work, if any)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from impact_common.domains import lease_free_domain
    from impact_common.processes import NodeProcess
    from impact_interfaces.srv import PlanImpact

    lease = lease_free_domain()
    domain = lease.domain
    env = {"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("bench_planner_client", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = node.create_client(PlanImpact, "/plan_impact")

    def request(sweep: bool, good: bool = True) -> PlanImpact.Request:
        r = PlanImpact.Request()
        if good:
            for vector, values in ((r.contact_point, point), (r.wall_normal, normal)):
                for axis, value in zip("xyz", values, strict=False):
                    setattr(vector, axis, float(value))
        r.return_sweep = sweep
        return r

    def call(r: PlanImpact.Request) -> tuple[float, PlanImpact.Response]:
        # spin_once until the answer, not spin_until_future_complete: rclpy 7.1.6's (the
        # latest Jazzy wheel) adds a done callback to the future on every spin, and the tasks
        # they become pile up in the executor (ros2/rclpy#1374, #1702): measured, each call
        # took about 45 us longer than the one before it, a refused request's round trip
        # 0.9 -> 29 ms over 600 calls, against a flat 0.5 ms this way
        start = time.perf_counter()
        future = client.call_async(r)
        deadline = start + 30.0
        while not future.done() and time.perf_counter() < deadline:
            executor.spin_once(timeout_sec=max(deadline - time.perf_counter(), 1e-3))
        if not future.done():
            raise RuntimeError("planner did not answer within 30 s")
        return (time.perf_counter() - start) * 1e3, future.result()

    if repeats is None:
        repeats = {"no_sweep": 60 if quick else 400, "sweep": 30 if quick else 200}
    repeats = {**repeats, "refused": 60}
    out: dict[str, list[float]] = {k: [] for k in repeats}
    args = ["-p", f"robot:={robot}"]
    with NodeProcess("impact_planner", "impact_planner", args, env=env, log_path=None):
        deadline = time.monotonic() + 60.0
        while not client.service_is_ready():
            executor.spin_once(timeout_sec=0.005)
            if time.monotonic() > deadline:
                raise RuntimeError("/plan_impact never appeared")
        out["matching"] = [call(request(False, good=False))[0]]
        ms, response = call(request(False))
        if not response.success:
            raise RuntimeError(f"the first plan was refused: {response.message}")
        out["first"] = [ms]
        for _ in range(10):  # warm up both ends
            call(request(False))
        for kind, count in repeats.items():
            req = request(kind == "sweep", good=kind != "refused")
            for _ in range(count):
                ms, response = call(req)
                if response.success != (kind != "refused"):
                    raise RuntimeError(f"unexpected answer: {response.message}")
                out[kind].append(ms)
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    lease.release()
    return out


def first_call_row(arm: str, lat: dict[str, list[float]]) -> dict:
    """The row of the first plan after /plan_impact appears beside the p50 of the rest (the
    first request's DDS matching, measured before it, in the label)."""
    first, p50 = lat["first"][0], _percentile(lat["no_sweep"], 50)
    matching = lat["matching"][0]
    return {
        "figure": (
            f"planner first plan after /plan_impact appears ({arm}; the very first request, "
            f"refused, took {matching:.0f} ms: DDS matching)"
        ),
        "value": first,
        "unit": "ms",
        "floor": "the same planner's p50 of later calls",
        "floor_value": p50,
        "target": "<= 1.5x the p50",
        "met": first <= 1.5 * p50,
    }


def run(quick: bool = False) -> list[dict]:
    """Measure; return rows {figure, value, unit, floor, floor_value, target, met}."""
    from impact_dynamics import ArmModel
    from impact_dynamics.planning.planner_choice import impact_planner

    planner = impact_planner(ArmModel(), np.asarray(KD), mechanism="closed_form")
    accuracy = planner.tolerance
    brute_ms, brute_best = _brute_force_ms(planner, accuracy)
    floor = f"brute-force grid at {accuracy:g} rad, same evaluator"

    pure = []
    for _ in range(50 if quick else 300):
        start = time.perf_counter()
        plan = planner.plan(POINT, NORMAL)
        pure.append((time.perf_counter() - start) * 1e3)
    agree = abs(plan.a_x - brute_best) / abs(brute_best)
    # the fast path pays: the same arm's self-motion traced by the general r = 1 mechanism
    traced = impact_planner(ArmModel(), np.asarray(KD), mechanism="traced", limit_margin=0.0)
    traced.plan(POINT, NORMAL)  # warm-up
    traced_ms = []
    for _ in range(3 if quick else 10):
        start = time.perf_counter()
        traced_plan = traced.plan(POINT, NORMAL)
        traced_ms.append((time.perf_counter() - start) * 1e3)
    traced_gap = abs(traced_plan.a_x - plan.a_x) / abs(plan.a_x)

    lat = service_latencies(quick)
    p50 = _percentile(lat["no_sweep"], 50)
    rows = [
        first_call_row("paper arm", lat),
        {
            "figure": "planner call latency without sweep, p50",
            "value": p50,
            "unit": "ms",
            "floor": floor,
            "floor_value": brute_ms,
            "target": f"<= {TARGET_MS:g} ms",
            "met": p50 <= TARGET_MS,
        },
        {
            "figure": "planner call latency without sweep, p99",
            "value": _percentile(lat["no_sweep"], 99),
            "unit": "ms",
            "floor": "refused request round trip, p99",
            "floor_value": _percentile(lat["refused"], 99),
            "target": "",
            "met": None,
        },
        {
            "figure": "planner call latency with sweep, p50",
            "value": _percentile(lat["sweep"], 50),
            "unit": "ms",
            "floor": floor,
            "floor_value": brute_ms,
            "target": "",
            "met": None,
        },
        {
            "figure": "planner call latency with sweep, p99",
            "value": _percentile(lat["sweep"], 99),
            "unit": "ms",
            "floor": "refused request round trip, p99",
            "floor_value": _percentile(lat["refused"], 99),
            "target": "",
            "met": None,
        },
        {
            "figure": "planner service overhead: refused request round trip, p50",
            "value": _percentile(lat["refused"], 50),
            "unit": "ms",
            "floor": "",
            "floor_value": None,
            "target": "",
            "met": None,
        },
        {
            "figure": "planner pure search in-process (no ROS), p50",
            "value": _percentile(pure, 50),
            "unit": "ms",
            "floor": floor,
            "floor_value": brute_ms,
            "target": f"best a_x within 1e-9 of the grid's (got {agree:.1e})",
            "met": agree <= 1e-9 or plan.a_x >= brute_best,
        },
        {
            "figure": "planner closed form (d = 2, n = 3) in-process, p50",
            "value": _percentile(pure, 50),
            "unit": "ms",
            "floor": "the traced mechanism on the same arm, p50",
            "floor_value": _percentile(traced_ms, 50),
            "target": f"faster than traced (a_x gap {traced_gap:.1e})",
            "met": _percentile(pure, 50) < _percentile(traced_ms, 50),
        },
    ]
    return rows


if __name__ == "__main__":
    sys.exit(cli(run))
