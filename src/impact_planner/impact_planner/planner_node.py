"""ROS 2 node `impact_planner`: serves `/plan_impact` (impact_interfaces/srv/PlanImpact).

The paper's impact planner (Section 4): for a wall (outward normal n, contact point p) it returns
the configuration on the self-motion of p that is best for the requested criterion, with the
net-only approach rates θ̇ = J_H⁺ v₀ u (u = −n) ready for `/impact_sim/reset`, the 1-D and the
sampled linear model's predictions and the stability limit of the sampled loop there. The
search is :func:`impact_dynamics.planning.planner_choice.impact_planner`'s, chosen by the
dimension r = n − m of the self-motion (r = 1: traced, by its closed form for a planar 3R such
as the paper's arm, by continuation otherwise; r ≥ 2: searched from many starts, the answer
saying how many distinct local optima it found); this module declares and converts.

The predictions are for the controller as it runs (:mod:`impact_dynamics.conditions`): the
request's ``activation`` and ``contact_phase``, the node's ``gravity`` (compensated),
``torque_limit``, ``contact_force_threshold`` and ``release_time`` (the controller's defaults);
with ``force_limit`` also the fastest approach whose predicted peak force stays under it.

Any serial arm: ``robot`` = ``paper_3r`` | ``planar_4r`` | ``panda``, or ``urdf_path`` and
``tip_frame``; ``kd`` then has the arm's n values (default: the robot's).

Several clients may call at once: the request queue is deep and the executable answers them in
turn (see :func:`main`). The service sits in a reentrant callback group and the planner is
immutable (no shared Pinocchio data), so a multi-threaded executor, as a test uses, also works
without a lock.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from impact_common.guard import CallbackGuard
from impact_common.params import (
    ParameterConfigError,
    declare_parameters,
    length,
)
from impact_common.robot_params import (
    declare_robot,
    for_arm,
)
from impact_common.spin import run_node
from impact_dynamics import ArmModel
from impact_dynamics.model.robots import LoadedRobot
from impact_dynamics.planning.impact_plan import ImpactPlan
from impact_dynamics.planning.plan_request import PlanningError
from impact_dynamics.planning.planner import ImpactPlanner
from impact_dynamics.planning.planner_choice import impact_planner
from impact_interfaces.srv import PlanImpact

from .planner_params import (
    ARM_PARAMETERS,
    CONTROLLER_SETTINGS,
    PARAMETERS,
    or_default,
    planner_settings,
)

#: The service, relative: in the node's namespace (``/plan_impact`` in the root one).
SERVICE_NAME = "plan_impact"
#: Requests the service's reader keeps before taking them. rclpy's default service QoS keeps
#: the last 10, so a burst of more than 10 concurrent requests lost the oldest ones (found by
#: test_several_clients_at_once: 20 requests in flight, 10 answered).
REQUEST_QUEUE_DEPTH = 1000
SERVICE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=REQUEST_QUEUE_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


class ImpactPlannerNode(Node):
    """The `impact_planner` node: parameters, the `/plan_impact` service, message conversion.

    Args:
        arm: the arm model (the paper's URDF when None); only read at construction.
        **node_kwargs: forwarded to :class:`rclpy.node.Node` (``context=``,
            ``parameter_overrides=``, …).

    Raises:
        ParameterConfigError: invalid start parameters.
    """

    def __init__(self, arm: ArmModel | None = None, **node_kwargs: Any) -> None:
        super().__init__("impact_planner", **node_kwargs)
        loaded, _ = declare_robot(self, ARM_PARAMETERS, gravity_name="gravity")
        if arm is not None:  # an arm given by the caller replaces the robot's
            loaded = LoadedRobot(
                arm, loaded.description, custom=arm.urdf_path != loaded.arm.urdf_path
            )
        self._loaded = loaded
        self._arm = loaded.arm
        self._values = declare_parameters(
            self,
            for_arm(
                PARAMETERS,
                {
                    "kd": (list(self._default_kd()), length, self._arm.n),
                    "torque_limit": (self._arm.effort_limits.tolist(), length, self._arm.n),
                },
            ),
        )
        self._joint_names = list(self._arm.joint_names)
        self._planner = self._build_planner(self._values)
        self.guard = CallbackGuard(self.get_logger())
        self.add_post_set_parameters_callback(
            self.guard.call("parameters", self._on_parameters_set)
        )
        self.calls = 0
        self.failures = 0
        self._warm_up()  # before the service appears: no caller pays the one-time work
        self._service = self.create_service(
            PlanImpact,
            SERVICE_NAME,
            self.guard.service("plan_impact", self._handle),
            qos_profile=SERVICE_QOS,
            callback_group=ReentrantCallbackGroup(),
        )
        self.get_logger().info(
            f"serving {self.resolve_service_name(SERVICE_NAME)} for joints {self._joint_names} "
            f"with parameters {self._values}"
        )

    def _warm_up(self) -> None:
        """One plan at the robot's own wall: the lazy imports, the first matrix exponentials
        and the search's set-up happen here, not in the first caller's answer (measured: the
        first call took 395 ms on the paper arm and 1.2 s on the Panda against 35 and 150 ms)."""
        desc = self._loaded.description
        try:
            plan = self._planner.plan(desc.wall_point, desc.wall_normal)
        except (PlanningError, ValueError) as exc:  # e.g. a custom arm's wall out of reach
            self.get_logger().info(f"no warm-up plan at the robot's wall ({exc})")
            return
        self._fill(PlanImpact.Response(), plan)  # the answer's message code, once

    # --- parameters ------------------------------------------------------------------------
    def _default_kd(self) -> tuple[float, ...]:
        kd = self._loaded.description.kd
        return kd if len(kd) == self._arm.n else (100.0,) * self._arm.n

    def _build_planner(self, values: dict[str, Any]) -> ImpactPlanner:
        settings = planner_settings(values)
        controller = {key: settings.pop(key) for key in CONTROLLER_SETTINGS}
        try:
            return impact_planner(
                self._arm,
                np.asarray(settings.pop("kd")),
                nominal=np.asarray(self._loaded.description.nominal_q),
                **settings,
            ).with_settings(**controller)
        except ValueError as exc:
            raise ParameterConfigError(f"invalid parameters: {exc}") from exc

    def _on_parameters_set(self, params: list) -> None:
        """Apply accepted run-time changes (the on-set callback already refused bad ones)."""
        values = dict(self._values)
        for param in params:
            if param.name in values:
                values[param.name] = param.value
        planner = self._planner.with_settings(**planner_settings(values))
        # two attribute stores; a concurrent call sees either the old or the new planner
        self._planner, self._values = planner, values

    # --- service ---------------------------------------------------------------------------
    def _handle(
        self, request: PlanImpact.Request, response: PlanImpact.Response
    ) -> PlanImpact.Response:
        """Answer one request; bad input gives success=false and a message naming the field.

        An exception other than :class:`PlanningError` is a bug: the guard answers it with
        ``success = false`` and "internal error: ..." and the node keeps serving."""
        self.calls += 1
        values, planner = self._values, self._planner
        sampled = {  # the sampled linear model's and the stability limit's settings
            "h2": or_default(request.h2, values["h2"]),
            "control_period": or_default(request.control_period, values["control_period"]),
        }
        try:
            plan = planner.plan(
                (request.contact_point.x, request.contact_point.y, request.contact_point.z),
                (request.wall_normal.x, request.wall_normal.y, request.wall_normal.z),
                criterion=request.criterion,
                approach_speed=or_default(request.approach_speed, values["approach_speed"]),
                h1=or_default(request.h1, values["h1"]),
                wall_stiffness=or_default(request.wall_stiffness, values["wall_stiffness"]),
                return_sweep=request.return_sweep,
                activation=request.activation,
                contact_phase=request.contact_phase,
                force_limit=request.force_limit if request.force_limit != 0.0 else math.nan,
                body_mass=request.body_mass if request.body_mass != 0.0 else math.inf,
                **sampled,
            )
        except PlanningError as exc:
            self.failures += 1
            response.success = False
            response.message = str(exc)
            return response
        self._fill(response, plan)
        return response

    def _fill(self, response: PlanImpact.Response, plan: ImpactPlan) -> None:
        response.success = True
        response.message = (
            f"best {plan.criterion} = {plan.criterion_value:.6g} on branch {plan.branch:+d} "
            f"at last-link angle {plan.link_angle:.6f} rad"
        )
        local_optima = plan.local_optima
        if local_optima:
            response.message = (
                f"best {plan.criterion} = {plan.criterion_value:.6g} among {local_optima} "
                f"distinct local optima found from {plan.starts} starts on the contact point"
            )
            response.local_optima = local_optima
        state = response.configuration
        state.header.stamp = self.get_clock().now().to_msg()
        state.name = self._joint_names
        state.position = plan.q.tolist()
        state.velocity = plan.dq.tolist()
        response.branch = plan.branch
        response.wall_angle = plan.wall_angle
        response.link_angle = plan.link_angle
        response.criterion_value = plan.criterion_value
        response.a_x = plan.a_x
        response.c_x = plan.c_x
        response.effective_mass = plan.effective_mass
        response.effective_mass_locked = plan.effective_mass_locked
        response.k_x_over_m_x = plan.k_x_over_m_x
        response.predicted_peak_penetration = plan.prediction.peak_penetration
        response.predicted_peak_force = plan.peak_force
        response.predicted_time_to_peak = plan.prediction.time_to_peak
        _fill_linear(response, plan)
        if plan.sweep is not None:
            sweep = plan.sweep
            response.sweep_link_angle = sweep.link_angle.tolist()
            response.sweep_branch = sweep.branch.tolist()
            response.sweep_wall_angle = sweep.wall_angle.tolist()
            response.sweep_a_x = sweep.a_x.tolist()
            response.sweep_k_x_over_m_x = sweep.k_x_over_m_x.tolist()
            response.sweep_effective_mass = sweep.effective_mass.tolist()
            response.sweep_predicted_penetration = sweep.peak_penetration.tolist()
            response.sweep_configurations = sweep.configurations.ravel().tolist()


def _fill_linear(response: PlanImpact.Response, plan: ImpactPlan) -> None:
    """The sampled model's prediction, the safe speed and the stability margin (REP 117)."""
    linear, stability = plan.linear, plan.stability
    if linear is not None:
        response.predicted_linear_peak_penetration = linear.peak_penetration
        response.predicted_linear_time_to_peak = linear.time_of_peak
        response.predicted_linear_peak_force = linear.peak_force
        duration = linear.contact_duration
        response.predicted_linear_contact_duration = duration  # +inf: it does not separate
    safe = plan.safe_speed
    response.max_approach_speed = safe.speed if safe else math.nan
    response.max_approach_speed_peak_force = safe.peak_force if safe else math.nan
    response.max_approach_speed_searched = bool(safe and safe.searched)
    response.max_approach_speed_limited_by = safe.limited_by if safe else ""
    response.max_approach_speed_joint_limit = safe.joint_speed_limit if safe else math.nan
    response.max_approach_speed_effective_mass = plan.safe_speed_effective_mass
    if stability is not None:  # +inf: no limit (REP 117)
        response.h1_stable_limit = stability.h1_limit
        response.stability_margin = stability.margin()
    else:
        response.h1_stable_limit = response.stability_margin = math.nan


def main(args: list[str] | None = None) -> int:
    """Entry point of the executable.

    A SingleThreadedExecutor answers concurrent clients one after the other (the request queue
    is deep, so none is dropped): a search holds the GIL, so overlapping calls gains nothing,
    while a multi-threaded executor's hand-offs cost (bench/README.md, "The planner's executor").
    """
    return run_node(ImpactPlannerNode, args, executor_factory=SingleThreadedExecutor)


if __name__ == "__main__":
    sys.exit(main())
