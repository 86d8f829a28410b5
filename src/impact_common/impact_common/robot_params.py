"""The ``robot`` parameters every node shares: which arm (issue 16), declared before the rest.

A node first declares :data:`ROBOT_PARAMETERS` (``robot``, ``urdf_path``, ``tip_frame``, and
its own extras such as ``gravity``), loads the arm with
:func:`impact_dynamics.model.robots.load_robot`, and then declares its remaining parameters with the
arm's sizes and defaults (:func:`for_arm`): joint-sized lists (``kd``, ``torque_limit``,
``initial_position_deg``) get n values, task-sized ones (``wall_point``, ``wall_normal``,
``default_normal``) m, and their defaults come from the robot's description. For the paper's
arm every table stays exactly as it was.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

from rclpy.node import Node

from impact_dynamics.conditions import DEFAULT_CONTACT_FORCE_THRESHOLD, DEFAULT_RELEASE_TIME
from impact_dynamics.model.robots import DEFAULT_ROBOT, LoadedRobot, load_robot, robot_names

from .params import (
    Check,
    ParameterConfigError,
    ParamSpec,
    declare_parameters,
    finite,
    length,
    non_negative,
    one_of,
)

ROBOT_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "robot",
        DEFAULT_ROBOT,
        f"the arm: {' | '.join(robot_names())} (paper_3r: the paper's planar 3R arm; "
        "planar_4r: a planar 4R arm; panda: Franka Emika Panda, tip panda_hand_tcp)",
        checks=(one_of(*robot_names()),),
    ),
    ParamSpec(
        "urdf_path",
        "",
        "URDF of another serial arm (empty: the robot's own, installed in impact_dynamics)",
    ),
    ParamSpec(
        "tip_frame",
        "",
        "frame of the URDF whose position is the task variable (empty: the robot's: tip, "
        "panda_hand_tcp)",
    ),
)


def gravity_parameter(role: str) -> ParamSpec:
    """The ``gravity`` parameter [m/s²] every node takes with the robot (it enters the arm
    model), ``role`` saying what this node does with it."""
    return ParamSpec(
        "gravity", [0.0, 0.0, 0.0], f"gravity in world [m/s^2]; {role}", checks=(length(3), finite)
    )


def gate_parameters(role: str) -> tuple[ParamSpec, ...]:
    """The contact gate's ``contact_force_threshold`` [N] and ``release_time`` [s] (the
    controller's, with its defaults), ``role`` saying what this node does with them."""
    return (
        ParamSpec(
            "contact_force_threshold",
            DEFAULT_CONTACT_FORCE_THRESHOLD,
            f"wall force magnitude that means contact [N]; {role}",
            checks=(non_negative,),
        ),
        ParamSpec(
            "release_time",
            DEFAULT_RELEASE_TIME,
            f"time out of contact before control stops, in state-stamp time [s]; {role}",
            checks=(non_negative,),
        ),
    )


def declare_robot(
    node: Node, extra: Sequence[ParamSpec] = (), *, gravity_name: str | None = None
) -> tuple[LoadedRobot, dict[str, Any]]:
    """Declare :data:`ROBOT_PARAMETERS` (and ``extra``) on ``node`` and load the arm.

    Args:
        extra: more parameters declared in the same stage (e.g. ``gravity``).
        gravity_name: the parameter of ``extra`` holding the gravity vector [m/s²], if any.

    Raises:
        ParameterConfigError: an invalid value, or an arm that cannot be loaded.
    """
    values = declare_parameters(node, (*ROBOT_PARAMETERS, *extra))
    gravity = values[gravity_name] if gravity_name else (0.0, 0.0, 0.0)
    try:
        loaded = load_robot(
            values["robot"],
            urdf_path=values["urdf_path"] or None,
            tip_frame=values["tip_frame"] or None,
            gravity=gravity,
        )
    except (ValueError, FileNotFoundError) as exc:
        raise ParameterConfigError(f"invalid parameters: robot: {exc}") from exc
    return loaded, values


def for_arm(
    specs: Sequence[ParamSpec], sized: Mapping[str, tuple[Any, Callable[[int], Check], int]]
) -> tuple[ParamSpec, ...]:
    """``specs`` adapted to the loaded arm, whichever it is (the paper arm's sizes and defaults
    are those the tables are written with, so its specs come out as they were).

    Args:
        sized: name → (default for this arm, size check factory such as ``length``, size);
            the spec's size check (its first check) is replaced, the others kept.
    """
    out = []
    for spec in specs:
        if spec.name in sized:
            default, check, size = sized[spec.name]
            spec = replace(spec, default=default, checks=(check(size), *spec.checks[1:]))
        out.append(spec)
    return tuple(out)
