"""The claim about the safe approach speed (the ``safe_speed`` experiment): at the planner's
v_max the simulated impact peaks at the force limit, 5 % faster it exceeds it; and what the
posture and the damping add over the effective mass alone (ISO/TS 15066's speed)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from impact_bringup.job.impact_run import ImpactRun
from impact_bringup.job.verdict import claim

#: How close to the force limit the impact at v_max must peak (the issue's 1 %).
SPEED_TOLERANCE = 0.01


def speed_claims(runs: Sequence[ImpactRun]) -> list[dict[str, Any]]:
    """The safe speed's claim among the job's impacts (none without a ``safe_speed`` impact)."""
    mine = [r for r in runs if r.experiment == "safe_speed"]
    if not mine:
        return []
    limit = float(mine[0].extra["force_limit"])
    held, parts = True, []
    for run in mine:
        extra, force = run.extra, run.metrics.peak_force
        bound = "joint speed" if extra["safe_speed"] >= extra["joint_speed_limit"] else "force"
        if extra["factor"] == 1.0:
            ok = force <= limit * (1 + SPEED_TOLERANCE) and (
                bound == "joint speed" or force >= limit * (1 - SPEED_TOLERANCE)
            )
        else:
            ok = force > limit
        held &= ok
        parts.append(
            f"{run.name} at {extra['factor'] * extra['safe_speed']:.4f} m/s ({bound}-bound): "
            f"{force:.2f} N"
        )
    speeds = {r.extra["posture"]: r.extra for r in mine if r.extra["factor"] == 1.0}
    beside = "; ".join(
        f"{posture} v_max {e['safe_speed']:.4f} m/s vs effective mass "
        f"{e['effective_mass_speed']:.4f} m/s"
        for posture, e in speeds.items()
    )
    return [
        claim(
            f"At the planner's max_approach_speed for F_max = {limit:g} N the simulated impact "
            f"peaks at F_max (within {SPEED_TOLERANCE * 100:g} %; below it where a joint's speed "
            "limit bounds the approach) and 5 % faster exceeds it (this suite)",
            held,
            "; ".join(parts) + (f"; {beside}" if beside else ""),
            force_limit=limit,
            speeds={p: e["safe_speed"] for p, e in speeds.items()},
            effective_mass_speeds={p: e["effective_mass_speed"] for p, e in speeds.items()},
        )
    ]
