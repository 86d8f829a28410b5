"""What the controller's detection delay does to the best posture, and what a faster loop buys.

The controller's default gate (``on_contact``) sees the wall at the first sample after the
contact's onset, so up to a whole control period in the wall is undamped
(:mod:`impact_dynamics.conditions`). For each arm at its default wall and each control period,
this report plans three postures — the a_x optimum (the paper's criterion), the least predicted
penetration for a controller damping from the first sample (``always``), and the least for the
gated controller (``on_contact``) — and predicts each impact under both gates with the path
model (:class:`impact_dynamics.linear.path_impact.PathImpactModel`, the model /plan_impact
answers with, which the tests hold within 0.5 % of the simulator). No ROS: the planner's and
the models' own code, as the planner node runs them.

    python -m impact_bringup.study.delay_report         # the three arms, T = 1, 0.5, 0.25 ms
    python -m impact_bringup.study.delay_report --robot panda --periods 0.001 0.0002
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from impact_dynamics.conditions import ImpactConditions
from impact_dynamics.linear.path_impact import PathImpactModel
from impact_dynamics.model.robots import ROBOTS, load_robot
from impact_dynamics.planning.planner_choice import impact_planner

#: The postures planned: (label, criterion, the gate the plan is for).
PLANS: tuple[tuple[str, str, str], ...] = (
    ("a_x", "a_x", "always"),
    ("least (always)", "peak_penetration", "always"),
    ("least (on_contact)", "peak_penetration", "on_contact"),
)
PERIODS = (1e-3, 5e-4, 2.5e-4)  # [s]


@dataclass(frozen=True)
class DelayRow:
    """One posture of one arm at one control period [s]: its predicted peak penetration [m]
    with the gate ``always`` and ``on_contact`` (the robot's K_D, h1 = h2 = 1, the URDF's
    torque limits, the robot's job gravity, compensated)."""

    robot: str
    period: float
    plan: str
    always: float
    on_contact: float

    @property
    def delay_cost(self) -> float:
        """on_contact / always − 1: what the detection delay costs here."""
        return self.on_contact / self.always - 1.0


def delay_rows(robot: str, periods: Sequence[float] = PERIODS) -> list[DelayRow]:
    """The report's rows for one arm (see the module)."""
    desc = ROBOTS[robot]
    arm = load_robot(robot).arm.with_gravity(desc.job_gravity)
    limits = tuple(float(v) for v in arm.effort_limits)
    planner = impact_planner(arm, np.asarray(desc.kd), nominal=np.asarray(desc.nominal_q))
    planner = planner.with_settings(torque_limit=limits)
    u = -np.asarray(desc.wall_normal, dtype=float)
    rows = []
    for period in periods:
        base = ImpactConditions(
            kd=desc.kd, torque_limit=limits, control_period=period, gravity=desc.job_gravity
        )
        for label, criterion, gate in PLANS:
            plan = planner.plan(
                desc.wall_point,
                desc.wall_normal,
                criterion=criterion,
                activation=gate,
                control_period=period,
            )
            peaks = {
                g: PathImpactModel.for_conditions(arm, plan.q, u, base.with_values(activation=g))
                .simulate(approach_speed=base.approach_speed)
                .impact.peak_penetration
                for g in ("always", "on_contact")
            }
            rows.append(DelayRow(robot, period, label, peaks["always"], peaks["on_contact"]))
    return rows


def markdown(rows: Sequence[DelayRow]) -> str:
    """The rows as a Markdown table (penetrations in mm)."""
    lines = [
        "| arm | period | posture | `always` [mm] | `on_contact` [mm] | delay costs |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.robot} | {r.period * 1e3:g} ms | {r.plan} | {r.always * 1e3:.5f} | "
            f"{r.on_contact * 1e3:.5f} | {r.delay_cost * 100:+.1f} % |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the report (see the module)."""
    p = argparse.ArgumentParser(prog="delay_report", description=__doc__.split("\n\n")[0])
    p.add_argument("--robot", nargs="+", default=list(ROBOTS), choices=list(ROBOTS))
    p.add_argument("--periods", nargs="+", type=float, default=list(PERIODS), help="[s]")
    args = p.parse_args(argv)
    if not all(0.0 < t <= 0.01 for t in args.periods):
        p.error("--periods must be in (0, 0.01] s")
    rows = [row for robot in args.robot for row in delay_rows(robot, args.periods)]
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
