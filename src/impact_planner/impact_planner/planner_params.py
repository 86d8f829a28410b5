"""The `impact_planner` node's parameters as one declarative table (as the controller's and the
simulator's are), and the planner settings and request defaults read from them."""

from __future__ import annotations

from typing import Any

from impact_common.params import ParamSpec, at_least, at_most, greater_than, length, positive
from impact_common.robot_params import gate_parameters, gravity_parameter
from impact_dynamics import paper
from impact_dynamics.planning.closed_form_search import DEFAULT_SAMPLES, DEFAULT_TOLERANCE
from impact_dynamics.planning.null_space import DEFAULT_STARTS
from impact_dynamics.planning.plan_request import PLANNING_MAX_CONDITION

#: Largest accepted ``samples`` and ``starts``: a bound on one request's work.
MAX_COUNT = 100000


def _count_parameter(name: str, default: int, description: str, *, minimum: int) -> ParamSpec:
    """A run-time count parameter accepted from ``minimum`` to :data:`MAX_COUNT`."""
    return ParamSpec(
        name, default, description, read_only=False, checks=(at_least(minimum), at_most(MAX_COUNT))
    )


PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "kd",
        list(paper.KD),
        "K_D diagonal [N m s/rad] (Table 1) used for a_x and k_x/m_x",
        read_only=False,
        checks=(length(3), positive),
    ),
    ParamSpec(
        "wall_stiffness",
        paper.WALL_STIFFNESS,
        "default wall stiffness K_e [N/m] when a request gives 0",
        read_only=False,
        checks=(positive,),
    ),
    ParamSpec(
        "approach_speed",
        paper.APPROACH_SPEED,
        "default approach speed v0 along -n [m/s] when a request gives 0",
        read_only=False,
        checks=(positive,),
    ),
    ParamSpec(
        "h1",
        paper.H1,
        "default net damping scale h1 (eq. 18) when a request gives 0",
        read_only=False,
        checks=(positive,),
    ),
    ParamSpec(
        "h2",
        1.0,
        "default null damping scale h2 (eq. 19) for the linear model and the stability limit "
        "when a request gives 0",
        read_only=False,
        checks=(at_least(0.0),),
    ),
    ParamSpec(
        "control_period",
        1e-3,
        "default controller period [s] for the linear model and the stability limit when a "
        "request gives 0 (0: the continuous law)",
        read_only=False,
        checks=(at_least(0.0),),
    ),
    ParamSpec(
        "torque_limit",
        [1000.0, 1000.0, 1000.0],
        "the controller's per-joint torque limits [N m] the prediction saturates with (the "
        "controller's default: the URDF's effort limits)",
        read_only=False,
        checks=(length(3), positive),
    ),
    *(
        ParamSpec(spec.name, spec.default, spec.description, read_only=False, checks=spec.checks)
        for spec in gate_parameters("the prediction's gate, as the controller's")
    ),
    _count_parameter(
        "samples",
        DEFAULT_SAMPLES,
        "closed-form traced self-motion (a planar 3R, the paper's arm): grid samples per elbow "
        "branch over a full turn of the last link's angle",
        minimum=16,
    ),
    ParamSpec(
        "tolerance",
        DEFAULT_TOLERANCE,
        "traced self-motion (r = 1): refinement tolerance on the last link's angle or on the "
        "curve parameter [rad]",
        read_only=False,
        checks=(positive,),
    ),
    ParamSpec(
        "max_condition",
        PLANNING_MAX_CONDITION,
        "configurations with cond(J H^-1 J^T) above this are excluded as singular",
        read_only=False,
        checks=(greater_than(1.0),),
    ),
    _count_parameter(
        "starts",
        DEFAULT_STARTS,
        "searched self-motion (r >= 2: the planar 4R, the Panda) and a continuation-traced one "
        "(r = 1 without a closed form): starts on the contact point",
        minimum=1,
    ),
)


#: Chosen with the arm, before the other parameters (impact_common.robot_params).
ARM_PARAMETERS: tuple[ParamSpec, ...] = (
    gravity_parameter("the prediction's: the controller compensates it"),
)


def planner_settings(values: dict[str, Any]) -> dict[str, Any]:
    """The planner settings among the node's parameter values, typed."""
    return {
        "kd": tuple(float(k) for k in values["kd"]),
        "samples": int(values["samples"]),
        "tolerance": float(values["tolerance"]),
        "starts": int(values["starts"]),
        "max_condition": float(values["max_condition"]),
        "torque_limit": tuple(float(v) for v in values["torque_limit"]),
        "contact_force_threshold": float(values["contact_force_threshold"]),
        "release_time": float(values["release_time"]),
    }


#: The settings of the controller the prediction is for (planner fields, not search settings).
CONTROLLER_SETTINGS = ("torque_limit", "contact_force_threshold", "release_time")


def or_default(value: float, default: float) -> float:
    """The request's value, or the parameter's default when it is 0 (others pass through:
    the planner refuses bad ones by name)."""
    return float(default) if value == 0.0 else float(value)
