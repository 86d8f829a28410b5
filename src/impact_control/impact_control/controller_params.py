"""The parameters of the ``impact_controller`` node: one table, apart from the node (the
ros2_controllers way), adapted to the loaded arm by :func:`controller_parameters`.

Run-time parameters: ``kd``, ``h1``, ``h2``, ``torque_limit`` (the law's gains, eqs. 16–20),
``wall_stiffness`` and ``control_period`` (inputs of the stability check of the sampled loop);
``ros2 param set`` refuses invalid values with a reason and the old value stays. Units: K_D
[N m s/rad], torques [N m], forces [N], times [s], speeds [rad/s], stiffness [N/m].

Any serial arm (``robot`` = ``paper_3r`` | ``planar_4r`` | ``panda``, or ``urdf_path`` and
``tip_frame``): joint-sized parameters then have the arm's n values and its defaults, a spatial
arm's ``default_normal`` three. ``gravity`` (non-zero) adds gravity compensation G(θ) to the
command. ``command_format`` = ``float64_multi_array`` publishes the torques as
std_msgs/Float64MultiArray on ``command_topic`` (a ros2_control forward effort controller's
``~/commands``) instead of a JointState; ``wrench_topic`` names the F/T wrench input (the force
of the environment on the tip, world frame).
"""

from __future__ import annotations

from typing import Any

from impact_common.hot_loop import EXECUTOR_PARAMETER
from impact_common.params import (
    Check,
    ParamSpec,
    at_most,
    finite,
    length,
    non_negative,
    nonzero_vector,
    one_of,
    positive,
)
from impact_common.robot_params import for_arm, gate_parameters, gravity_parameter
from impact_dynamics import paper
from impact_dynamics.model.robots import LoadedRobot

from .law import ACTIVATIONS, DEFAULT_NORMAL

N_JOINTS = 3
COMMAND_FORMATS = ("joint_state", "float64_multi_array")
#: Largest accepted K_D entry [N m s/rad] and h1, h2: far above any useful value, low enough
#: that no torque of the law can overflow.
MAX_KD = 1e6
MAX_SCALE = 1e3

#: The law's gains (:class:`~.law.ImpactControlLaw`'s keyword arguments, eqs. 16–20), all
#: changeable while running: (name, the paper arm's default, description, checks). For another
#: arm :func:`controller_parameters` sizes ``kd`` and ``torque_limit`` (the first check).
LAW_GAINS: tuple[tuple[str, Any, str, tuple[Check, ...]], ...] = (
    (
        "kd",
        list(paper.KD),
        "diagonal of K_D [N m s/rad] (eq. 16, Table 1)",
        (length(N_JOINTS), positive, at_most(MAX_KD)),
    ),
    ("h1", paper.H1, "net damping scale (eq. 18)", (non_negative, at_most(MAX_SCALE))),
    ("h2", paper.H2, "null damping scale (eq. 19)", (non_negative, at_most(MAX_SCALE))),
    (
        "torque_limit",
        [1000.0, 1000.0, 1000.0],
        "per-joint torque limit [N m]; null torque is given up before net torque",
        (length(N_JOINTS), positive),
    ),
)
RUNTIME_GAINS: tuple[str, ...] = tuple(name for name, *_ in LAW_GAINS)

PARAMETERS: tuple[ParamSpec, ...] = (
    *(
        ParamSpec(name, default, description, read_only=False, checks=checks)
        for name, default, description, checks in LAW_GAINS
    ),
    ParamSpec(
        "activation",
        "on_contact",
        "on_contact: no damping until the wall force exceeds contact_force_threshold, none "
        "again after release_time out of contact (gravity compensation is sent throughout); "
        "always: damping from the first state; may change at run time (the gate starts over)",
        read_only=False,
        checks=(one_of(*ACTIVATIONS),),
    ),
    *gate_parameters("the gate opens at the first state whose wall force exceeds it"),
    ParamSpec(
        "state_timeout",
        0.5,
        "no valid joint state for this long (steady clock) -> one zero-torque command [s]",
        checks=(positive,),
    ),
    ParamSpec(
        "default_normal",
        list(DEFAULT_NORMAL),
        "wall normal (outward, task axes) used for a_x before any contact [unit vector]",
        checks=(length(2), finite, nonzero_vector),
    ),
    ParamSpec(
        "max_joint_speed",
        0.0,
        "joint states with a |speed| above this are dropped [rad/s]; 0: the URDF's velocity "
        "limits (10 rad/s for the paper's arm), 50 rad/s where the URDF gives none",
        checks=(non_negative,),
    ),
    ParamSpec(
        "max_wall_force",
        1e4,
        "wrenches with a force magnitude above this are dropped [N]",
        checks=(positive,),
    ),
    ParamSpec(
        "wall_stiffness",
        paper.WALL_STIFFNESS,
        "wall stiffness K_e [N/m] assumed by the stability check of the sampled loop",
        read_only=False,
        checks=(positive,),
    ),
    ParamSpec(
        "control_period",
        1e-3,
        "period at which joint states arrive (the torque is held that long) [s], for the "
        "stability check of the sampled loop",
        read_only=False,
        checks=(positive,),
    ),
    EXECUTOR_PARAMETER,
    ParamSpec(
        "command_format",
        "joint_state",
        "joint_state: sensor_msgs/JointState on command_topic (stamp = answered state); "
        "float64_multi_array: std_msgs/Float64MultiArray of the torques (a ros2_control "
        "forward effort controller's commands)",
        checks=(one_of(*COMMAND_FORMATS),),
    ),
    ParamSpec(
        "command_topic",
        "joint_commands",
        "topic of the torque command (relative: in the node's namespace)",
    ),
    ParamSpec(
        "wrench_topic",
        "wall/wrench",
        "WrenchStamped of the wall's force on the tip (relative: in the node's namespace)",
    ),
)

#: Chosen with the arm, before the other parameters (impact_common.robot_params).
ARM_PARAMETERS: tuple[ParamSpec, ...] = (
    gravity_parameter(
        "non-zero adds gravity compensation G(q) to the command, sent whether the contact "
        "gate is open or not"
    ),
)

#: Parameters that change the stability limit of the sampled loop.
STABILITY_INPUTS = ("kd", "h1", "h2", "wall_stiffness", "control_period")


def controller_parameters(loaded: LoadedRobot) -> tuple[ParamSpec, ...]:
    """:data:`PARAMETERS` for the loaded arm: ``kd`` and ``torque_limit`` with its n values and
    defaults, ``default_normal`` with its m task axes (unchanged for the paper's arm)."""
    arm, desc = loaded.arm, loaded.description
    return for_arm(
        PARAMETERS,
        {
            "kd": (list(desc.kd), length, arm.n),
            "torque_limit": (arm.effort_limits.tolist(), length, arm.n),
            "default_normal": (list(desc.wall_normal), length, arm.m),
        },
    )
