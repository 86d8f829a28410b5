"""The main job's parameters (:class:`JobConfig`), for the paper's arm or any other.

Every arm takes the same experiments; what differs is its data, read from its
:class:`impact_dynamics.model.robots.RobotDescription` by :meth:`JobConfig.for_robot`: the wall, K_D
and the test posture (the paper's test configuration for ``paper_3r``, the nominal one of
another arm), brought onto the contact point by inverse kinematics for the baseline.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from impact_bringup.job.registry import REGISTRY
from impact_bringup.prediction import ImpactPredictor
from impact_dynamics import ArmModel, paper
from impact_dynamics.conditions import ACTIVATIONS, ImpactConditions
from impact_dynamics.model.robots import DEFAULT_ROBOT, ROBOTS, load_robot


@dataclass
class JobConfig:
    """Parameters of one main-job run (SI units, radians).

    The defaults are the paper's (its arm, wall, K_D and test configuration); use
    :meth:`for_robot` for another arm."""

    #: names of registered experiments, run in this order (default: all, in registry order)
    experiments: tuple[str, ...] = field(default_factory=lambda: tuple(REGISTRY))
    wall_point: tuple[float, ...] = paper.WALL_POINT
    wall_normal: tuple[float, ...] = paper.WALL_NORMAL
    approach_speed: float = paper.APPROACH_SPEED
    #: the test posture of Figs. 4-6 and the planner's baseline [rad] (one angle per joint)
    test_q: tuple[float, ...] = tuple(math.radians(v) for v in paper.TEST_Q_DEG)
    fig4_h1: tuple[float, ...] = (0.0, 1.0, 5.0, 20.0)
    h1_values: tuple[float, ...] = (0.0, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
    h2_values: tuple[float, ...] = (0.01, 0.1, 1.0, 10.0)
    fig5_h1: float = 0.01
    fig6_h2: float = 1.0
    sweep_points: int = 20
    duration: float = 0.1
    kd: tuple[float, ...] = paper.KD
    wall_stiffness: float = paper.WALL_STIFFNESS
    #: the simulator's publish period = the lockstep controller's period [s]
    control_period: float = 1e-3
    #: Fig. 6 is extended by these fractions of the stability limit on h1 (baseline)
    fig6_limit_fractions: tuple[float, ...] = (0.9, 0.97)
    #: the ``stability`` experiment's h1, as a fraction of the limit (> 1: unstable)
    beyond_limit_fraction: float = 1.03
    #: the planner's least-penetration answer is compared with its neighbours on the
    #: self-motion, this far [rad] along ± each null-space direction
    planner_neighbour_step: float = math.radians(0.5)
    #: the arm (impact_dynamics.model.robots)
    robot: str = DEFAULT_ROBOT
    #: the controller's gate for every impact: ``always`` (the paper's analysis: damping from
    #: the first sample, every impact starting at the wall) or ``on_contact`` (the
    #: controller's default); the ``default_controller`` experiment runs the other one too
    activation: str = "always"
    #: gravity in the world [m/s²] (simulator, controller compensation, planner, predictions);
    #: the robot's job gravity by default (zero for the planar arms, −z for the Panda)
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: the ``safe_speed`` experiment's force limit F_max [N]: ISO/TS 15066's transient force
    #: for the hand (example value, config/body_regions.yaml), on the job's wall
    force_limit: float = 280.0

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise ValueError(
                f"activation must be one of {', '.join(ACTIVATIONS)}, got {self.activation!r}"
            )

    @classmethod
    def for_robot(cls, robot: str = DEFAULT_ROBOT, **values: Any) -> JobConfig:
        """The job for the arm ``robot``: its wall, K_D and test posture (its
        :class:`~impact_dynamics.model.robots.RobotDescription`), then ``values`` (None: the
        default)."""
        desc = ROBOTS[robot]
        config = cls(
            robot=robot,
            wall_point=tuple(desc.wall_point),
            wall_normal=tuple(desc.wall_normal),
            kd=tuple(desc.kd),
            test_q=tuple(desc.nominal_q),
            gravity=tuple(desc.job_gravity),
        )
        return replace(config, **{k: v for k, v in values.items() if v is not None})

    def conditions(
        self,
        h1: float = 1.0,
        h2: float = 1.0,
        torque_limit: tuple[float, ...] | None = None,
        activation: str | None = None,
    ) -> ImpactConditions:
        """The impact's conditions of this job's impacts at h1, h2 (the controller's gate,
        ``activation`` or the job's, its K_D and torque limits, the wall, the approach, the
        period and gravity)."""
        return ImpactConditions(
            h1=float(h1),
            wall_stiffness=self.wall_stiffness,
            approach_speed=self.approach_speed,
            h2=float(h2),
            kd=tuple(self.kd),
            control_period=self.control_period,
            torque_limit=torque_limit,
            activation=activation or self.activation,
            gravity=tuple(float(g) for g in self.gravity),  # type: ignore[arg-type]
        )

    def predictor(self, arm: ArmModel, normal: np.ndarray) -> ImpactPredictor:
        """The predictions of this job's impacts: its :meth:`conditions` (the arm's effort
        limits, as the job gives the controller) over its recorded window."""
        return ImpactPredictor(arm, normal, self.conditions(), self.duration)

    @property
    def baseline_name(self) -> str:
        """What the baseline configuration is called in the claims."""
        return ROBOTS[self.robot].baseline_name

    def planned_impacts(self) -> int:
        """How many impacts the chosen experiments run (for progress)."""
        return sum(REGISTRY[name].impacts(self) for name in self.experiments)


@functools.cache
def job_arm(robot: str) -> ArmModel:
    """The arm of the robot named ``robot`` (a key of :data:`ROBOTS`), loaded once per process:
    the job's command line, its wall check, its node parameters, its runner and its animation
    share it (all on the job's main thread; the planner answers on a scratch copy).

    Raises:
        ValueError: unknown robot.
    """
    return load_robot(robot).arm
