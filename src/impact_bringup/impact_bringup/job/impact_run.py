"""One impact of the main job as a record: what was asked, measured and predicted, or why it was
skipped; and its CSV rows (one per joint state, joined by stamp with contact and command)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from impact_bringup.graph.client import ImpactWindow
from impact_bringup.metrics import ImpactMetrics


def _identity(name: str, experiment: str, q: Sequence[float]) -> dict[str, Any]:
    """The keys every impact's summary starts with: its name, experiment and q [deg]."""
    return {"name": name, "experiment": experiment, "q_deg": [math.degrees(v) for v in q]}


@dataclass(frozen=True)
class SkippedImpact:
    """An impact that was not run because its configuration cannot give one, and why."""

    name: str
    experiment: str
    q: list[float]
    reason: str

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        return {**_identity(self.name, self.experiment, self.q), "reason": self.reason}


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
            **_identity(self.name, self.experiment, self.q),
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


#: The per-joint columns of the paper arm's CSV: position, rate, torque, command of joint i.
PAPER_JOINT_COLUMNS = ("q{}", "dq{}", "tau{}", "cmd{}")


def csv_header(
    joints: Sequence[str],
    columns: tuple[str, str, str, str] = PAPER_JOINT_COLUMNS,
    axes: Sequence[int] = (0, 1),
) -> tuple[str, ...]:
    """The columns of :func:`window_rows`, in its order.

    Args:
        joints: what names each joint in its columns (the paper arm's: "1", "2", "3").
        columns: format strings of the position, rate, torque and command columns, each
            filled with a joint's name.
        axes: the task axes (0 = x, 1 = y, 2 = z) of the tip's columns.
    """
    q, dq, tau, cmd = ([c.format(j) for j in joints] for c in columns)
    return (
        "t",
        *q,
        *dq,
        *tau,
        "penetration",
        "normal_velocity",
        "normal_force",
        *(f"tip_{'xyz'[a]}" for a in axes),
        "in_contact",
        *cmd,
        "ctrl_active",
        "ctrl_saturated",
        "ctrl_a_x",
        "peak_penetration",
        "peak_penetration_t",
    )


def window_rows(window: ImpactWindow, n: int = 3, axes: Sequence[int] = (0, 1)) -> list[list[Any]]:
    """One CSV row per joint state of the window, joined by stamp with contact and command.

    Args:
        n: the arm's joints (the paper's: 3).
        axes: the task axes of the tip's columns (the paper's: x, y).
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
            xyz = (contact.tip.x, contact.tip.y, contact.tip.z)
            tip = [xyz[a] for a in axes]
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
            contact_row, peak_row = [math.nan] * (4 + len(axes)), [math.nan] * 2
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
