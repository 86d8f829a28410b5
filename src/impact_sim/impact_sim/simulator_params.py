"""The `impact_sim` node's parameters and QoS, declared once here (the node only reads them).

:data:`ARM_PARAMETERS` are declared with the robot (``gravity`` [m/s²] enters the arm model),
then :data:`PARAMETERS`, sized for the loaded arm (:func:`impact_common.robot_params.for_arm`:
``initial_position_deg`` has the arm's n joint angles, ``wall_point`` and ``wall_normal`` its m
task axes). Units are in each description: lengths [m], angles [deg], times [s] of sim time
unless marked wall clock. Here too: the QoS of the node's topics, and :func:`stepper_of`, the
wall (paper Section 3.2) and the RK4 integrator (Section 5.2) that the values describe.
"""

from __future__ import annotations

import math
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from impact_common import params
from impact_common.hot_loop import EXECUTOR_PARAMETER
from impact_common.params import ParamSpec, between, finite, length, non_negative, one_of, positive
from impact_common.robot_params import declare_robot, for_arm, gravity_parameter
from impact_dynamics import ArmModel, paper
from impact_dynamics.model.robots import LoadedRobot

from .contact import CONTACT_MODELS, Wall
from .stepper import Stepper, substeps_per_period

MODES = ("realtime", "lockstep")
COMMAND_RELIABILITY = {
    "reliable": ReliabilityPolicy.RELIABLE,
    "best_effort": ReliabilityPolicy.BEST_EFFORT,
}

#: Publishers keep the last 100 samples so a reliable recorder that falls briefly behind a
#: lockstep run loses nothing; what a subscriber sees is set by its own (depth-1) QoS.
OUTPUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
#: ``/robot_description``: published once, transient local as robot_state_publisher does.
LATCHED_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def command_qos(reliability: str) -> QoSProfile:
    """The ``/joint_commands`` subscription's QoS for ``command_reliability``.

    Depth-1 input: only the newest command matters. Best effort by default: it matches
    reliable and best-effort (sensor-data QoS) controllers alike. ``reliable`` is for
    lockstep runs (the main job): a lost command would stall the lockstep run (it waits for
    the command of each state, reporting a stall after ``lockstep_timeout``).
    """
    return QoSProfile(depth=1, reliability=COMMAND_RELIABILITY[reliability])


PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "initial_position_deg",
        list(paper.TEST_Q_DEG),
        "joint angles at start and for resets without a position [deg]",
        checks=(length(3), finite),
    ),
    ParamSpec(
        "approach_speed",
        paper.APPROACH_SPEED,
        "tip speed along -n at start [m/s], net motion only (theta_dot = J_H+ v u)",
        checks=(non_negative,),
    ),
    ParamSpec(
        "wall_point", list(paper.WALL_POINT), "a point on the wall [m]", checks=(length(2), finite)
    ),
    ParamSpec(
        "wall_normal",
        list(paper.WALL_NORMAL),
        "outward normal of the wall, toward the arm (normalised)",
        checks=(length(2), finite, params.nonzero_vector),
    ),
    ParamSpec("wall_stiffness", paper.WALL_STIFFNESS, "K_e [N/m]", checks=(positive,)),
    ParamSpec(
        "contact_model",
        "ideal_spring",
        "ideal_spring | kelvin_voigt | hunt_crossley",
        checks=(one_of(*CONTACT_MODELS),),
    ),
    ParamSpec("wall_damping", 0.0, "kelvin_voigt damper D [N s/m]", checks=(non_negative,)),
    ParamSpec(
        "hunt_crossley_damping",
        0.0,
        "hunt_crossley d [s/m]: f = K x (1 + d x_dot)",
        checks=(non_negative,),
    ),
    ParamSpec("publish_period", 1e-3, "publish period [s] (sim time)", checks=(positive,)),
    ParamSpec("substep", 1e-4, "RK4 step [s]; divides publish_period", checks=(positive,)),
    ParamSpec("mode", "realtime", "realtime | lockstep", checks=(one_of(*MODES),)),
    ParamSpec(
        "command_reliability",
        "best_effort",
        "QoS reliability of the /joint_commands subscription: reliable | best_effort",
        checks=(one_of("reliable", "best_effort"),),
    ),
    ParamSpec("real_time_factor", 1.0, "realtime: sim seconds per wall second", checks=(positive,)),
    ParamSpec(
        "command_timeout",
        5e-3,
        "realtime: zero torque when the command is older [s sim time]",
        checks=(positive,),
    ),
    ParamSpec(
        "lockstep_timeout",
        1.0,
        "lockstep: a wait for the command of a state longer than this wall time [s] is "
        "reported as a stall (warning, ContactState.stalls); the wait goes on, nothing is "
        "stepped without the command",
        checks=(positive,),
    ),
    ParamSpec(
        "start_run_duration",
        0.0,
        "lockstep: sim time [s] run from the start state, then paused (0: paused until "
        "/impact_sim/run or a reset)",
        checks=(non_negative,),
    ),
    ParamSpec(
        "reset_run_duration",
        1.0,
        "lockstep: sim time [s] run after a reset whose request gives no run_duration, then "
        "paused (0: stay paused)",
        checks=(non_negative,),
    ),
    ParamSpec(
        "max_penetration",
        0.05,
        "divergence guard: deepest accepted penetration [m]",
        checks=(positive,),
    ),
    ParamSpec(
        "max_joint_speed",
        0.0,
        "resets with a joint |speed| above this are refused [rad/s]; 0: the URDF's velocity "
        "limits (10 rad/s for the paper's arm), 50 rad/s where the URDF gives none",
        checks=(non_negative,),
    ),
    ParamSpec(
        "realtime_priority",
        0,
        "realtime: SCHED_FIFO priority 1..99 of the thread running the 1 kHz timer "
        "(0: normal scheduling); needs CAP_SYS_NICE, else a warning and normal scheduling",
        checks=(between(0, 99),),
    ),
    ParamSpec(
        "rate_report_period",
        5.0,
        "realtime: log the achieved rate every this many wall s",
        checks=(positive,),
    ),
    ParamSpec(
        "marker_rate",
        50.0,
        "rate of /impact_sim/markers [Hz, wall clock]; 0: no markers",
        checks=(between(0.0, 1000.0),),
    ),
    ParamSpec(
        "tf_rate",
        50.0,
        "rate of /tf, every moving URDF joint's transform [Hz, wall clock]; 0: no /tf "
        "(/tf_static is published once regardless)",
        checks=(between(0.0, 1000.0),),
    ),
    ParamSpec(
        "frame_prefix",
        "",
        "put before every frame name of /tf, /tf_static, the markers and the wrench (as "
        "robot_state_publisher's frame_prefix: e.g. left/ for two arms in one /tf)",
        checks=(params.frame_prefix,),
    ),
    ParamSpec(
        "publish_clock",
        True,
        "publish /clock (sim time); false for all but one simulator of a graph (one clock)",
    ),
    ParamSpec(
        "marker_force_scale",
        0.01,
        "length of the force arrow per newton of wall force [m/N]",
        checks=(positive,),
    ),
    ParamSpec(
        "marker_path_length",
        100,
        "tip positions kept for the drawn path (at most one per marker message, 0.1 mm apart; "
        "cleared on reset)",
        checks=(between(0, 100000),),
    ),
    EXECUTOR_PARAMETER,
)


#: Chosen with the arm, before the other parameters (impact_common.robot_params).
ARM_PARAMETERS: tuple[ParamSpec, ...] = (gravity_parameter("zero, as in the paper (Section 5.2)"),)


def declare_simulator_parameters(node: Node) -> tuple[LoadedRobot, dict[str, Any]]:
    """Declare the robot, :data:`ARM_PARAMETERS` and :data:`PARAMETERS` on ``node``.

    Returns:
        The loaded arm and every parameter's start value by name.

    Raises:
        ParameterConfigError: an invalid value, or an arm that cannot be loaded.
    """
    loaded, arm_values = declare_robot(node, ARM_PARAMETERS, gravity_name="gravity")
    desc = loaded.description
    n, m = loaded.arm.n, loaded.arm.m
    sized = {
        "initial_position_deg": ([math.degrees(v) for v in desc.nominal_q], length, n),
        "wall_point": (list(desc.wall_point), length, m),
        "wall_normal": (list(desc.wall_normal), length, m),
    }
    values = params.declare_parameters(node, for_arm(PARAMETERS, sized))
    values.update(arm_values)
    return loaded, values


def stepper_of(arm: ArmModel, p: dict[str, Any]) -> Stepper:
    """The wall and the integrator that the parameter values ``p`` describe (state not set).

    Raises:
        ValueError: a publish period that is not a whole number of substeps, or a wall or
            stepper that refuses its values.
    """
    substeps_per_period(p["publish_period"], p["substep"])
    wall = Wall(
        point=tuple(p["wall_point"]),
        normal=tuple(p["wall_normal"]),
        stiffness=p["wall_stiffness"],
        model=p["contact_model"],
        damping=p["wall_damping"],
        hunt_crossley_damping=p["hunt_crossley_damping"],
    )
    return Stepper(
        arm,
        wall,
        period=p["publish_period"],
        substep=p["substep"],
        max_penetration=p["max_penetration"],
    )
