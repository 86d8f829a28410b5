"""The main job for another arm (issue 16): ``--robot panda`` (or ``planar_4r``).

The Panda's scenario: a table (a plane with normal +z) at a reachable contact point (default
(0.5, 0, 0.2) m). The planner (over ROS, /plan_impact) gives the configurations with the largest
a_x and the least predicted penetration on the self-motion of the point; the simulator (lockstep)
runs the impacts at those and at the nominal configuration (the inverse kinematics solution
nearest to Franka's ready pose), and along a spread of self-motion configurations (the Fig. 8
analogue: peak penetration vs a_x). The paper's claims machinery
(:func:`impact_bringup.claims.evaluate_claims`) judges the reduction, with "the paper's test
configuration" read as the nominal one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from sensor_msgs.msg import JointState

from impact_bringup.client import ImpactWindow
from impact_bringup.experiments import JobConfig
from impact_bringup.impact_run import ImpactRun, csv_header, window_rows
from impact_bringup.runner import ExperimentRunner
from impact_dynamics import ImpactConditions
from impact_dynamics.null_space import NullSpacePlanner
from impact_dynamics.robots import ROBOTS, load_robot
from impact_dynamics.task_indices import impact_indices
from impact_interfaces.srv import PlanImpact, ResetSimulation

#: Words of the paper arm's claims and what they mean in another arm's scenario.
BASELINE_WORDS = ("the paper's test configuration", "the nominal configuration")
#: The per-joint columns of another arm's CSV, each filled with the joint's name.
ARM_JOINT_COLUMNS = ("{}", "d_{}", "tau_{}", "cmd_{}")


def set_xyz(vector: Any, values: Sequence[float]) -> None:
    """Write a 2-D or 3-D vector into a geometry_msgs Point or Vector3 (z = 0 for a 2-D one)."""
    vector.x, vector.y, vector.z = [*map(float, values), 0.0][:3]


def arm_job_config(
    robot: str,
    *,
    wall_point: tuple[float, ...] | None = None,
    wall_normal: tuple[float, ...] | None = None,
    approach_speed: float = 0.1,
    duration: float = 0.1,
    sweep_points: int = 6,
) -> JobConfig:
    """The job's parameters for ``robot`` (its default wall unless given)."""
    desc = ROBOTS[robot]
    return JobConfig(
        experiments=("fig78", "planner"),
        wall_point=tuple(wall_point or desc.wall_point),
        wall_normal=tuple(wall_normal or desc.wall_normal),
        approach_speed=approach_speed,
        sweep_points=sweep_points,
        duration=duration,
        kd=desc.kd,
        robot=robot,
        paper_q_deg=tuple(math.degrees(v) for v in desc.nominal_q),
    )


def arm_suite_overrides(config: JobConfig) -> dict[str, dict[str, Any]]:
    """Each node's parameters for another arm: the robot and every arm-sized parameter (the
    installed params files hold the paper arm's values)."""
    arm = load_robot(config.robot).arm
    robot = {"robot": config.robot}
    return {
        "impact_sim": {
            **robot,
            "mode": "lockstep",
            "command_reliability": "reliable",
            "lockstep_timeout": 1.0,
            "initial_position_deg": list(config.paper_q_deg),
            "wall_point": list(config.wall_point),
            "wall_normal": list(config.wall_normal),
            "wall_stiffness": config.wall_stiffness,
            "approach_speed": config.approach_speed,
        },
        "impact_controller": {
            **robot,
            "use_sim_time": True,
            "kd": list(config.kd),
            "torque_limit": arm.effort_limits.tolist(),
            "default_normal": list(config.wall_normal),
            "activation": "always",
        },
        "impact_planner": {
            **robot,
            "kd": list(config.kd),
            "wall_stiffness": config.wall_stiffness,
        },
    }


def nominal_contact_configuration(config: JobConfig) -> np.ndarray:
    """The inverse kinematics solution onto the contact point from the robot's nominal
    configuration (the configuration a user without the planner would take) [rad]."""
    loaded = load_robot(config.robot)
    planner = NullSpacePlanner.from_arm(loaded.arm, config.kd)
    q, err = planner.project(
        np.asarray(loaded.description.nominal_q)[None], np.asarray(config.wall_point, float)
    )
    if err[0] > 1e-9:
        raise ValueError(
            f"the nominal configuration's inverse kinematics does not reach "
            f"{list(config.wall_point)} m ({err[0]:.3g} m off)"
        )
    return q[0]


class ArmExperimentRunner(ExperimentRunner):
    """:class:`ExperimentRunner` for another arm: n joints, a 3-D (or planar) wall."""

    def __init__(
        self,
        client: Any,
        recorder: Any,
        csv_dir: Path,
        config: JobConfig,
        progress: Any = None,
    ) -> None:
        super().__init__(client, recorder, csv_dir, config, progress)
        self.search = NullSpacePlanner.from_arm(self.arm, config.kd)
        self.nominal = nominal_contact_configuration(config)
        self.csv_header = csv_header(
            self.arm.joint_names, ARM_JOINT_COLUMNS, spatial=self.arm.m == 3
        )

    def load_arm(self, config: JobConfig) -> Any:
        """The job's robot (impact_dynamics.robots)."""
        return load_robot(config.robot).arm

    def paper_q(self) -> np.ndarray:
        """The baseline: the nominal configuration's inverse kinematics solution [rad]."""
        return self.nominal.copy()

    def indices(self, q: np.ndarray, h1: float) -> tuple[dict[str, float], dict[str, float]]:
        """Indices at q along u = −n and eq. 35's prediction (Pinocchio H and J)."""
        k = self.arm.kinematics(q)
        cfg = self.config
        ind = impact_indices(
            k.J,
            k.H_inv,
            -self.normal,
            np.asarray(cfg.kd),
            ImpactConditions(h1, cfg.wall_stiffness, cfg.approach_speed),
            max_condition=1e12,
        )
        indices = {
            "a_x": ind.a_x,
            "c_x": ind.c_x,
            "effective_mass": ind.effective_mass,
            "effective_mass_locked": ind.effective_mass_locked,
            "k_x_over_m_x": ind.k_x_over_m_x,
        }
        return indices, self.one_d_prediction(max(ind.a_x, 0.0), ind.c_x)

    def reset_request(self, q: np.ndarray) -> ResetSimulation.Request:
        """Reset at q with the net-only approach, the wall (a 3-D plane) moved there."""
        request = ResetSimulation.Request()
        request.state = JointState(name=list(self.arm.joint_names), position=[float(v) for v in q])
        request.approach_speed = float(self.config.approach_speed)
        request.move_wall = True
        set_xyz(request.wall_point, self.config.wall_point)
        set_xyz(request.wall_normal, self.normal)
        return request

    def plan_request(self, criterion: str = "a_x", sweep: bool = False) -> PlanImpact.Request:
        """A /plan_impact request for the configured wall (3-D)."""
        cfg = self.config
        request = PlanImpact.Request()
        request.criterion = criterion
        request.approach_speed = float(cfg.approach_speed)
        request.h1 = 1.0
        request.wall_stiffness = float(cfg.wall_stiffness)
        request.return_sweep = sweep
        set_xyz(request.contact_point, self.config.wall_point)
        set_xyz(request.wall_normal, self.normal)
        return request

    def window_rows(self, window: ImpactWindow) -> list[list[Any]]:
        """One CSV row per joint state, joined by stamp with contact and command (n joints)."""
        return window_rows(window, self.arm.n, spatial=self.arm.m == 3)

    planner_check_applies = False

    def own_experiment(self, name: str) -> Any:
        """The self-motion sweep of a general arm (:meth:`fig78`) replaces the planar one."""
        return self.fig78 if name == "fig78" else None

    def fig78(self) -> list[ImpactRun]:
        """Impacts along the self-motion: 2 × sweep_points configurations on the contact point,
        spread evenly over the range of a_x found by the search's projected samples."""
        point = np.asarray(self.config.wall_point, dtype=float)
        q, err = self.search.project(self.search._starts(512), point)
        q = q[err <= 1e-9]
        conditions = ImpactConditions(1.0, self.config.wall_stiffness, self.config.approach_speed)
        ind, valid = self.search.evaluate(q, -self.normal, conditions)
        q, a_x = q[valid], ind.a_x[valid]
        order = np.argsort(a_x)
        count = 2 * self.config.sweep_points
        picks = np.unique(np.linspace(0, order.size - 1, count).round().astype(int))
        runs = []
        for i, k in enumerate(order[picks]):
            run = self.run_impact(f"fig78_s{i:02d}", "fig78", q[k], 1.0, 1.0, branch=1)
            if run is not None:
                runs.append(run)
        self.total -= count - len(picks)
        return runs


def rename_baseline(claims: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The paper arm's claims read for another arm: its test configuration is the nominal one."""
    old, new = BASELINE_WORDS
    return [
        {**c, "claim": c["claim"].replace(old, new), "evidence": c["evidence"].replace(old, new)}
        for c in claims
    ]


def write_arm_figures(results: dict[str, list[ImpactRun]], out: Path, robot: str) -> list[Path]:
    """Peak penetration vs a_x over the self-motion, with the planner's configurations and the
    nominal one marked (the Fig. 8 analogue of another arm)."""
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    sweep = sorted(results.get("fig78", []), key=lambda r: r.indices["a_x"])
    if sweep:
        xs = [r.indices["a_x"] for r in sweep]
        ax.plot(xs, [r.metrics.peak_penetration * 1e3 for r in sweep], "o", label="simulated")
        ax.plot(
            xs,
            [r.predicted.get("peak_penetration", math.nan) * 1e3 for r in sweep],
            "o",
            mfc="none",
            label="1-D model (eq. 35)",
        )
    markers = {
        "planner_a_x_optimum": ("*", "planner: largest a_x"),
        "planner_peak_penetration_optimum": ("P", "planner: least predicted penetration"),
        "planner_paper_configuration": ("X", "nominal configuration"),
    }
    for run in results.get("planner", []):
        marker, label = markers.get(run.name, ("s", run.name))
        ax.plot(run.indices["a_x"], run.metrics.peak_penetration * 1e3, marker, ms=11, label=label)
    ax.set_xlabel("a_x [1/s]")
    ax.set_ylabel("peak penetration [mm]")
    ax.set_title(f"{robot}: peak penetration vs a_x over the self-motion")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / f"{robot}_penetration_vs_ax.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]
