"""The arms the suite knows by name, and how a name (or a URDF and a tip frame) becomes an arm.

Three arms ship in ``config/``:

- ``paper_3r``: the paper's planar 3R arm (Table 1), the default everywhere;
- ``planar_4r``: a planar 4R arm, whose contact points have a two-parameter self-motion;
- ``panda``: the Franka Emika Panda (7 joints, spatial), tip frame ``panda_hand_tcp``.

Each :class:`RobotDescription` gives the URDF, the tip frame, the task axes (x, y for a planar
arm, x, y, z for a spatial one), a nominal configuration, default damping gains K_D and a
default wall (a point the nominal configuration's tip touches, with the wall's outward normal).
Any other serial arm is given by ``urdf_path`` and ``tip_frame``; its task axes are found from
the model (:func:`detect_task_axes`). No ROS import here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import paper
from .arm import DEFAULT_TIP_FRAME, ArmModel, config_path

SPATIAL_AXES: tuple[int, int, int] = (0, 1, 2)
PLANAR_AXES: tuple[int, int] = (0, 1)
DEFAULT_ROBOT = "paper_3r"
#: What the paper calls its baseline configuration (the paper arm's ``baseline_name``).
PAPER_BASELINE = "the paper's test configuration"


@dataclass(frozen=True)
class RobotDescription:
    """A named arm.

    Attributes:
        name: the ``robot`` parameter's value.
        urdf_file: file name in ``config/`` (installed to ``share/impact_dynamics/config``).
        tip_frame: frame whose position is the task variable.
        task_axes: world axes of the task space (x, y: planar; x, y, z: spatial).
        nominal_q: a nominal configuration [rad] (the paper's test configuration for
            ``paper_3r``, Franka's "ready" pose for ``panda``).
        kd: default diagonal of K_D [N m s/rad].
        wall_point: default contact point [m], in the task axes.
        wall_normal: default outward wall normal (toward the arm), in the task axes.
        description: one line for logs and help texts.
        baseline_name: what the main job calls the nominal configuration on its contact point
            (the baseline the planner's configurations are judged against).
        docs_folder: where ``make docs`` writes this arm's results, under ``docs/`` ("" for
            the paper's arm: ``docs/`` itself; another arm: its name).
        job_gravity: gravity [m/s²] of this arm's main job and study (the nodes' ``gravity``
            parameter stays zero by default): zero for a planar arm moving in a horizontal
            plane, as in the paper (Section 5.2); 9.81 m/s² along −z for the Panda on its table.
    """

    name: str
    urdf_file: str
    tip_frame: str
    task_axes: tuple[int, ...]
    nominal_q: tuple[float, ...]
    kd: tuple[float, ...]
    wall_point: tuple[float, ...]
    wall_normal: tuple[float, ...]
    description: str
    baseline_name: str = "the nominal configuration"
    docs_folder: str = ""
    job_gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def planar(self) -> bool:
        """True when the task is the x–y plane."""
        return len(self.task_axes) == 2

    def urdf_path(self) -> Path:
        """The installed (or source-tree) URDF of this arm."""
        return config_path(self.urdf_file)


def _planar_arm(
    name: str,
    urdf_file: str,
    *,
    nominal_q: tuple[float, ...],
    kd: tuple[float, ...],
    wall_point: tuple[float, float],
    description: str,
    baseline_name: str = "the nominal configuration",
    docs_folder: str = "",
) -> RobotDescription:
    """A planar arm of ``config/``: tip frame ``tip``, task axes x, y, and the default wall
    facing it along −x (outward normal (−1, 0), the paper's)."""
    return RobotDescription(
        name=name,
        urdf_file=urdf_file,
        tip_frame="tip",
        task_axes=PLANAR_AXES,
        nominal_q=nominal_q,
        kd=kd,
        wall_point=wall_point,
        wall_normal=paper.WALL_NORMAL,
        description=description,
        baseline_name=baseline_name,
        docs_folder=docs_folder,
    )


ROBOTS: dict[str, RobotDescription] = {
    robot.name: robot
    for robot in (
        # the paper's numbers have one home: the test configuration, Table 1's K_D, the wall
        _planar_arm(
            "paper_3r",
            "arm.urdf",
            nominal_q=tuple(math.radians(v) for v in paper.TEST_Q_DEG),
            kd=paper.KD,
            wall_point=paper.WALL_POINT,
            description="the paper's planar 3R arm (Table 1)",
            baseline_name=PAPER_BASELINE,
        ),
        _planar_arm(
            "planar_4r",
            "planar_4r.urdf",
            # (60°, −45°, −75.5°, −10.3°): the tip at (1.6, 0) m to 1e-15 m
            nominal_q=(math.pi / 3, -math.pi / 4, -1.3177388456804475, -0.17904803816259265),
            kd=(200.0, 150.0, 100.0, 60.0),
            wall_point=(1.6, 0.0),
            description="a planar 4R arm (two-parameter self-motion)",
            docs_folder="planar_4r",
        ),
        RobotDescription(
            name="panda",
            urdf_file="panda.urdf",
            tip_frame="panda_hand_tcp",
            task_axes=SPATIAL_AXES,
            # Franka's "ready" pose; its TCP is at (0.307, 0, 0.487) m, pointing down
            nominal_q=(0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4),
            # K_D [N m s/rad]: low on the light wrist (joint 7's inertia is 0.0067 kg m²), so
            # the 1 kHz zero-order-hold loop stays far inside its stability limit: the largest
            # eigenvalue of H⁻¹ K_D over 2000 random configurations is 732 1/s (× 1 ms < 2)
            kd=(10.0, 10.0, 10.0, 10.0, 2.0, 2.0, 0.5),
            wall_point=(0.5, 0.0, 0.2),
            wall_normal=(0.0, 0.0, 1.0),
            description="Franka Emika Panda (7 joints, spatial; tip panda_hand_tcp)",
            docs_folder="panda",
            job_gravity=(0.0, 0.0, -9.81),
        ),
    )
}


@dataclass(frozen=True)
class LoadedRobot:
    """An arm loaded from a :class:`RobotDescription` or a URDF path.

    Attributes:
        arm: the Pinocchio model.
        description: the named description (for a custom URDF: the named robot's values where
            they fit this arm, else derived from the model).
        custom: True when ``urdf_path`` replaced the named robot's URDF.
    """

    arm: ArmModel
    description: RobotDescription
    custom: bool

    @property
    def is_paper_arm(self) -> bool:
        """True for the paper's arm loaded from its own URDF (the unchanged code paths)."""
        return self.description.name == DEFAULT_ROBOT and not self.custom


def robot_names() -> tuple[str, ...]:
    """The names the ``robot`` parameter accepts."""
    return tuple(ROBOTS)


def detect_task_axes(arm: ArmModel, samples: int = 8, tolerance: float = 1e-9) -> tuple[int, ...]:
    """x, y when the tip of ``arm`` moves only in a plane z = const, else x, y, z.

    Checked at the zero configuration (clipped into the limits) and ``samples`` seeded random
    configurations inside the joint limits: planar when the tip's z and the z row of its
    position Jacobian do not change.
    """
    model, data = arm.model, arm.data
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -math.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, math.pi)
    rng = np.random.default_rng(0)
    configurations = [np.clip(np.zeros(arm.n), lower, upper)]
    configurations += [rng.uniform(lower, upper) for _ in range(samples)]
    heights = []
    for q in configurations:
        J6 = pin.computeFrameJacobian(model, data, q, arm.tip_frame_id, pin.LOCAL_WORLD_ALIGNED)
        heights.append(float(data.oMf[arm.tip_frame_id].translation[2]))
        if np.max(np.abs(J6[2])) > tolerance:
            return SPATIAL_AXES
    return PLANAR_AXES if max(heights) - min(heights) <= tolerance else SPATIAL_AXES


def load_robot(
    robot: str = DEFAULT_ROBOT,
    *,
    urdf_path: str | Path | None = None,
    tip_frame: str | None = None,
    gravity: Sequence[float] = (0.0, 0.0, 0.0),
) -> LoadedRobot:
    """The arm named ``robot``, or the URDF ``urdf_path`` with tip frame ``tip_frame``.

    Args:
        robot: a key of :data:`ROBOTS`.
        urdf_path: a URDF replacing the named robot's (empty or None: the robot's own).
        tip_frame: the tip frame (empty or None: the robot's, ``tip`` for the paper's arm).
        gravity: gravity in world [m/s²].

    Raises:
        ValueError: unknown robot, missing frame, or a nominal configuration that does not fit.
        FileNotFoundError: the URDF does not exist.
    """
    if robot not in ROBOTS:
        raise ValueError(f"robot must be one of {', '.join(ROBOTS)}; got {robot!r}")
    named = ROBOTS[robot]
    custom = bool(urdf_path)
    frame = tip_frame or named.tip_frame
    if not custom and robot == DEFAULT_ROBOT:
        # exactly the arm the suite always loaded (honours $IMPACT_ARM_URDF)
        arm = ArmModel(None, tip_frame=frame or DEFAULT_TIP_FRAME, gravity=gravity)
        return LoadedRobot(arm, named, custom=False)
    path = Path(urdf_path) if custom else named.urdf_path()
    probe = ArmModel(path, tip_frame=frame, task_axes=SPATIAL_AXES, gravity=gravity)
    axes = detect_task_axes(probe) if custom else named.task_axes
    arm = ArmModel(path, tip_frame=frame, task_axes=axes, gravity=gravity)
    description = named
    if custom:
        description = _describe_custom(named, arm, frame)
    elif len(named.nominal_q) != arm.n or len(named.kd) != arm.n:
        raise ValueError(f"the description of {robot!r} does not fit its URDF ({arm.n} joints)")
    return LoadedRobot(arm, description, custom=custom)


def _describe_custom(named: RobotDescription, arm: ArmModel, frame: str) -> RobotDescription:
    """A description of a custom URDF: the named robot's values where their sizes fit."""
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -math.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, math.pi)
    nominal = (
        tuple(float(v) for v in np.clip(named.nominal_q, lower, upper))
        if len(named.nominal_q) == arm.n
        else tuple(float(v) for v in np.clip(np.zeros(arm.n), lower, upper))
    )
    kd = named.kd if len(named.kd) == arm.n else (100.0,) * arm.n
    m = len(arm.task_axes)
    wall_normal = named.wall_normal if len(named.wall_normal) == m else (0.0,) * (m - 1) + (1.0,)
    tip = arm.tip_position(np.asarray(nominal))
    return RobotDescription(
        name=named.name,
        urdf_file=str(arm.urdf_path),
        tip_frame=frame,
        task_axes=arm.task_axes,
        nominal_q=nominal,
        kd=tuple(float(v) for v in kd),
        wall_point=tuple(float(v) for v in tip),
        wall_normal=tuple(float(v) for v in wall_normal),
        description=f"{arm.urdf_path.name} (tip {frame})",
        baseline_name=named.baseline_name,
        docs_folder=named.docs_folder,
    )
