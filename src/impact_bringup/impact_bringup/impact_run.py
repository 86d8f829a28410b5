"""One impact of the main job as a record: what was asked, measured and predicted, or why it was
skipped; and its CSV rows (one per joint state, joined by stamp with contact and command)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from impact_bringup.client import ImpactWindow
from impact_bringup.metrics import ImpactMetrics


@dataclass(frozen=True)
class SkippedImpact:
    """An impact that was not run because its configuration cannot give one, and why."""

    name: str
    experiment: str
    q: list[float]
    reason: str

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        return {
            "name": self.name,
            "experiment": self.experiment,
            "q_deg": [math.degrees(v) for v in self.q],
            "reason": self.reason,
        }


@dataclass
class ImpactRun:
    """One recorded impact: what was asked, what the simulator measured, what eq. 35 predicts."""

    name: str
    experiment: str
    q: list[float]
    h1: float
    h2: float
    start_time: float
    metrics: ImpactMetrics
    predicted: dict[str, float]
    indices: dict[str, float]
    extra: dict[str, Any] = field(default_factory=dict)
    csv: str = ""
    counts: dict[str, int] = field(default_factory=dict)
    trace_t: list[float] = field(default_factory=list)
    trace_penetration: list[float] = field(default_factory=list)
    predicted_linear: dict[str, Any] = field(default_factory=dict)
    error_budget: dict[str, float] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary (no traces)."""
        return {
            "name": self.name,
            "experiment": self.experiment,
            "q_deg": [math.degrees(v) for v in self.q],
            "h1": self.h1,
            "h2": self.h2,
            "sim_start_time": self.start_time,
            "measured": self.metrics.as_dict(),
            "predicted_1d": self.predicted,
            "predicted_linear": self.predicted_linear,
            "error_budget_1d": self.error_budget,
            "indices": self.indices,
            "csv": self.csv,
            "messages": self.counts,
            **self.extra,
        }


CSV_HEADER = (
    "t",
    "q1",
    "q2",
    "q3",
    "dq1",
    "dq2",
    "dq3",
    "tau1",
    "tau2",
    "tau3",
    "penetration",
    "normal_velocity",
    "normal_force",
    "tip_x",
    "tip_y",
    "in_contact",
    "cmd1",
    "cmd2",
    "cmd3",
    "ctrl_active",
    "ctrl_saturated",
    "ctrl_a_x",
    "peak_penetration",
    "peak_penetration_t",
)


def window_rows(window: ImpactWindow, n: int = 3, spatial: bool = False) -> list[list[Any]]:
    """One CSV row per joint state of the window, joined by stamp with contact and command.

    Args:
        n: the arm's joints (the paper's: 3).
        spatial: the tip has three coordinates (a spatial arm), else (x, y).
    """
    by_stamp: dict[str, dict[int, Any]] = {
        topic: {m.stamp_ns: m.msg for m in window.messages[topic]}
        for topic in ("/impact_sim/contact", "/joint_commands", "/impact_controller/state")
    }
    nan = [math.nan] * n
    rows = []
    for rec in window.messages["/joint_states"]:
        js, stamp = rec.msg, rec.stamp_ns
        contact = by_stamp["/impact_sim/contact"].get(stamp)
        command = by_stamp["/joint_commands"].get(stamp)
        state = by_stamp["/impact_controller/state"].get(stamp)
        if contact:
            tip = (contact.tip.x, contact.tip.y, contact.tip.z)[: 3 if spatial else 2]
            contact_row = [
                contact.penetration,
                contact.normal_velocity,
                contact.normal_force,
                *tip,
                int(contact.in_contact),
            ]
            # the largest penetration within the step that ended here, and when
            peak_row = [
                contact.peak_penetration,
                contact.peak_penetration_time - window.start_ns / 1e9,
            ]
        else:
            contact_row, peak_row = [math.nan] * (6 + spatial), [math.nan] * 2
        rows.append(
            [
                (stamp - window.start_ns) / 1e9,
                *js.position,
                *js.velocity,
                *(js.effort if len(js.effort) == n else nan),
                *contact_row,
                *(command.effort if command and len(command.effort) == n else nan),
                *(
                    [int(state.active), int(state.saturated), state.a_x]
                    if state
                    else [math.nan] * 3
                ),
                *peak_row,
            ]
        )
    return rows
