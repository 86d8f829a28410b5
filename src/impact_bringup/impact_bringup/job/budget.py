"""Why the paper's 1-D model misses: its error split into causes, and the stability limit.

Each impact's ``error_budget`` (from :meth:`ExperimentRunner.linear_prediction`) holds the
change of the predicted peak, relative to the simulated one, as the sampled linear model's
effects are switched off one after the other (:class:`impact_dynamics.linear.sampled_impact.
ErrorBudget`): ``hold`` (held torque → continuous law), ``null_motion`` (→ h2 = 0),
``sliding`` (→ eq. 35), and ``nonlinear`` (the simulation vs the linear model). They add up to
``total``, the 1-D model's error. This module tabulates and summarises them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from impact_bringup.job.impact_run import ImpactRun

CAUSES = ("hold", "null_motion", "sliding", "nonlinear")


def _runs(results: dict[str, list[ImpactRun]]) -> list[ImpactRun]:
    return [r for runs in results.values() for r in runs if r.error_budget]


def budget_table(results: dict[str, list[ImpactRun]]) -> list[str]:
    """One line per impact: the 1-D error and its causes [% of the simulated peak]."""
    head = (
        f"{'impact':<34s} {'h1':>6s} {'h2':>6s} {'1-D err':>8s} {'hold':>7s} {'null':>7s} "
        f"{'sliding':>7s} {'rest':>7s}   [% of the simulated peak]"
    )
    lines = [head, "-" * len(head)]
    for r in _runs(results):
        b = r.error_budget
        lines.append(
            f"{r.name:<34s} {r.h1:6g} {r.h2:6g} {b['total'] * 100:+8.2f} "
            + " ".join(f"{b[c] * 100:+7.2f}" for c in CAUSES)
        )
    return lines


def budget_summary(results: dict[str, list[ImpactRun]]) -> dict[str, Any]:
    """Per cause over all impacts: the largest magnitude (with the impact) and the median."""
    runs = _runs(results)
    if not runs:
        return {}
    out: dict[str, Any] = {}
    for cause in (*CAUSES, "total"):
        values = np.array([r.error_budget[cause] for r in runs])
        k = int(np.argmax(np.abs(values)))
        out[cause] = {
            "median": float(np.median(values)),
            "largest": float(values[k]),
            "largest_at": runs[k].name,
        }
    return out


def stability_summary(results: dict[str, list[ImpactRun]]) -> dict[str, Any]:
    """The stability limit on h1 used by Fig. 6 and the ``stability`` experiment, and how the
    simulated joint speeds grew on either side of it."""
    runs = [r for runs in results.values() for r in runs if "h1_limit" in r.extra]
    if not runs:
        return {}
    limit = runs[0].extra["h1_limit"]
    return {
        "h1_limit": limit,
        "h1_limit_free": next(
            (r.extra["h1_limit_free"] for r in runs if "h1_limit_free" in r.extra), math.nan
        ),
        "impacts": [
            {
                "name": r.name,
                "h1": r.h1,
                "fraction_of_limit": r.extra.get("limit_fraction"),
                "joint_speed_growth": r.extra.get("joint_speed_growth"),
            }
            for r in runs
        ],
    }
