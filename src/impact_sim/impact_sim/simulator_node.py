"""ROS 2 node `impact_sim`: the paper's ROBSIM, the 3-DOF arm hitting a spring wall at 1 kHz.

Thin plumbing around :class:`impact_sim.stepper.Stepper`: parameters, topics, the reset service
and the two stepping modes.

Topics (published every step, QoS reliable, depth 1): ``/joint_states`` (position [rad],
velocity [rad/s], effort = applied torque [N m]), ``/wall/wrench`` (the wall's force on the tip,
frame ``world``), ``/impact_sim/contact`` (ContactState), ``/clock`` (sim time from 0).
Subscribes ``/joint_commands`` (torques in effort, stamp = stamp of the state answered).
Service ``/impact_sim/reset`` (ResetSimulation).

Refused, counted in ``dropped_commands`` (ContactState) and never applied: commands with wrong
names or lengths, non-finite torques, torques above the URDF's effort limits, stamps in the
future. Resets outside the joint limits, above ``max_joint_speed``, with the tip inside the wall
or a wall point beyond ±1e6 m are refused with the reason and change nothing. An exception
while handling a command, a reset or a timer is caught at the node's edge (the command is
dropped and counted; the reset answers ``success = false``), logged, and the node keeps running.
For viewers (RViz, Foxglove): ``/robot_description`` (std_msgs/String, the URDF, published once,
transient local as robot_state_publisher does) and ``/impact_sim/markers``
(visualization_msgs/MarkerArray, frame ``world``: :mod:`impact_sim.scene`), published from a
wall-clock timer at ``marker_rate`` [Hz] (0: off), never from the step itself, and only built
while someone subscribes.

Modes:

- ``realtime``: a wall-clock timer keeps ``steps = elapsed × real_time_factor / period``,
  catching up missed steps (each counted as late when run more than a period after it was due);
  the latest command is held while its stamp is younger than ``command_timeout`` (sim time).
  ``realtime_priority`` > 0 puts the thread running the timer under SCHED_FIFO (opt-in).
- ``lockstep``: state k is published, the command stamped with state k triggers the step; with
  no such command within ``lockstep_timeout`` (wall clock) the step is taken with zero torque.

Any serial arm (``robot`` = ``paper_3r`` | ``planar_4r`` | ``panda``, or ``urdf_path`` and
``tip_frame``): ``initial_position_deg`` then has the arm's n values (default: its nominal
configuration), and a spatial arm's ``wall_point`` / ``wall_normal`` three (a plane of any point
and normal; default: the robot's, the Panda's table at (0.5, 0, 0.2) m facing +z). Messages keep
their fields: for a spatial arm the tip, wall point and normal and the wrench carry z too, and a
reset may move the wall to any 3-D plane.
"""

from __future__ import annotations

import math
import os
import sys
import time
from array import array
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from impact_common.guard import CallbackGuard
from impact_common.hot_loop import EXECUTOR_PARAMETER
from impact_common.joint_state import InvalidMessage, JointStateReader
from impact_common.params import (
    ParameterConfigError,
    ParamSpec,
    between,
    declare_parameters,
    finite,
    length,
    non_negative,
    nonzero_vector,
    one_of,
    positive,
)
from impact_common.robot_params import declare_robot, for_arm
from impact_common.spin import run_node
from impact_dynamics import ArmModel, inverse_task_mass, paper
from impact_interfaces.msg import ContactState
from impact_interfaces.srv import ResetSimulation

from .contact import CONTACT_MODELS, Wall, check_substep
from .realtime_schedule import RealtimeSchedule
from .scene import SceneStyle, impact_scene
from .scene_msgs import MarkerArrayBuilder
from .stepper import DivergenceError, Stepper, substeps_per_period, validate_reset

MODES = ("realtime", "lockstep")
COMMAND_RELIABILITY = {
    "reliable": ReliabilityPolicy.RELIABLE,
    "best_effort": ReliabilityPolicy.BEST_EFFORT,
}

#: Least tip motion [m] between two points of the drawn path.
PATH_RESOLUTION = 1e-4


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
        checks=(length(2), finite, nonzero_vector),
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
        0.05,
        "lockstep: step with zero torque when no command came within this wall time [s]",
        checks=(positive,),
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
ARM_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("gravity", [0.0, 0.0, 0.0], "gravity in world [m/s^2]", checks=(length(3), finite)),
)


def _stamp(total_ns: int, msg: Time) -> Time:
    msg.sec, msg.nanosec = divmod(total_ns, 1_000_000_000)
    return msg


class SimulatorNode(Node):
    """The `impact_sim` node (see the module docstring for its interface).

    Args:
        node_kwargs: forwarded to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``).

    Raises:
        ParameterConfigError: invalid start parameters.
    """

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("impact_sim", **node_kwargs)
        loaded, arm_values = declare_robot(self, ARM_PARAMETERS, gravity_name="gravity")
        desc = loaded.description
        n, m = loaded.arm.n, loaded.arm.m
        p = declare_parameters(
            self,
            for_arm(
                PARAMETERS,
                loaded,
                {
                    "initial_position_deg": ([math.degrees(v) for v in desc.nominal_q], length, n),
                    "wall_point": (list(desc.wall_point), length, m),
                    "wall_normal": (list(desc.wall_normal), length, m),
                },
            ),
        )
        p.update(arm_values)
        try:
            substeps_per_period(p["publish_period"], p["substep"])
            self._arm = loaded.arm
            wall = Wall(
                point=tuple(p["wall_point"]),
                normal=tuple(p["wall_normal"]),
                stiffness=p["wall_stiffness"],
                model=p["contact_model"],
                damping=p["wall_damping"],
                hunt_crossley_damping=p["hunt_crossley_damping"],
            )
            self._stepper = Stepper(
                self._arm,
                wall,
                period=p["publish_period"],
                substep=p["substep"],
                max_penetration=p["max_penetration"],
            )
            self._initial_q = np.radians(p["initial_position_deg"])
            self._speed_limits = self._arm.speed_limits(p["max_joint_speed"])
            q, dq = validate_reset(
                self._arm,
                wall,
                self._initial_q,
                None,
                p["approach_speed"],
                speed_limits=self._speed_limits,
            )
            self._check_substep(wall, q)
        except (ValueError, FileNotFoundError) as exc:
            raise ParameterConfigError(f"invalid parameters: {exc}") from exc
        self._stepper.set_state(q, dq)
        self._mode: str = p["mode"]
        self._period_ns = round(p["publish_period"] * 1e9)
        self._command_timeout_ns = round(p["command_timeout"] * 1e9)
        self._lockstep_timeout = float(p["lockstep_timeout"])
        effort = np.where(self._arm.effort_limits > 0, self._arm.effort_limits, np.inf)
        self._reader = JointStateReader(self._arm.joint_names, bounds={"effort": (-effort, effort)})
        self._zero = np.zeros(self._arm.n)
        self.guard = CallbackGuard(self.get_logger())

        # counters and command state
        self.dropped_commands = 0
        self.timeout_steps = 0
        self.late_steps = 0
        self.steps_published = 0
        self._command = self._zero
        self._command_stamp_ns = -1
        self._last_drop_reason = ""

        # Depth-1 input: only the newest command matters. Best effort by default: it matches
        # reliable and best-effort (sensor-data QoS) controllers alike. `reliable` is for
        # deterministic lockstep runs (the main job), where a command lost under load would
        # stall a step until lockstep_timeout and then apply zero torque.
        qos = QoSProfile(depth=1, reliability=COMMAND_RELIABILITY[p["command_reliability"]])
        # Publishers keep the last 100 samples so a reliable recorder that falls briefly behind
        # a lockstep run loses nothing; what a subscriber sees is set by its own (depth-1) QoS.
        out_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self._pub_joints = self.create_publisher(JointState, "/joint_states", out_qos)
        self._pub_wrench = self.create_publisher(WrenchStamped, "/wall/wrench", out_qos)
        self._pub_contact = self.create_publisher(ContactState, "/impact_sim/contact", out_qos)
        self._pub_clock = self.create_publisher(Clock, "/clock", out_qos)
        self.create_subscription(
            JointState,
            "/joint_commands",
            self.guard.message(
                "joint_commands", self._on_command, lambda _msg, reason: self._drop(reason)
            ),
            qos,
        )
        self.create_service(
            ResetSimulation, "/impact_sim/reset", self.guard.service("reset", self._on_reset)
        )
        self._init_messages()

        self._init_viewer_topics(p)
        self._publish()
        if self._mode == "realtime":
            self._wall_period = p["publish_period"] / p["real_time_factor"]
            self._schedule = RealtimeSchedule(self._wall_period, time.monotonic())
            self._rate_report_period = float(p["rate_report_period"])
            self.achieved_rate = 0.0
            self._priority = int(p["realtime_priority"])
            self.create_timer(
                self._wall_period, self.guard.call("realtime_timer", self._on_realtime_timer)
            )
        else:
            self._published_at = time.monotonic()
            self.create_timer(
                self._lockstep_timeout / 4.0,
                self.guard.call("lockstep_timer", self._on_lockstep_timer),
            )
        self.get_logger().info(
            f"{self._mode} simulation, {self._stepper.n_substeps} RK4 substeps of "
            f"{self._stepper.substep * 1e3:.3g} ms per {p['publish_period'] * 1e3:.3g} ms step, "
            f"wall {wall.model} K_e = {wall.stiffness:g} N/m at {list(wall.point)} "
            f"normal {list(wall.normal)}; parameters {p}"
        )

    # --- public read-only view (tests, benchmarks) -----------------------------------------
    @property
    def stepper(self) -> Stepper:
        """The integrator and its state (do not step it from outside the node's executor)."""
        return self._stepper

    @property
    def stamp_ns(self) -> int:
        """Sim time of the last published state [ns]."""
        return self._stepper.steps * self._period_ns

    def _check_substep(self, wall: Wall, q: np.ndarray) -> None:
        """Refuse a substep too coarse for ``wall`` at ``q`` (ValueError names a stable one)."""
        kin = self._arm.kinematics(q)
        inverse_mass = float(np.linalg.eigvalsh(inverse_task_mass(kin.J, kin.H_inv))[-1])
        check_substep(wall, inverse_mass, self._stepper.substep, self._stepper.period)

    # --- viewers -------------------------------------------------------------------------
    def _init_viewer_topics(self, p: dict[str, Any]) -> None:
        """/robot_description once (latched) and the marker timer (when marker_rate > 0)."""
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self._pub_description = self.create_publisher(String, "/robot_description", latched)
        self._pub_description.publish(String(data=self._arm.urdf_path.read_text()))
        # own scratch data, not the stepper's
        self._scene_arm = ArmModel(
            self._arm.urdf_path,
            tip_frame=self._arm.model.frames[self._arm.tip_frame_id].name,
            task_axes=self._arm.task_axes,
        )
        self._marker_builder = MarkerArrayBuilder()
        self._scene_style = SceneStyle(force_scale=float(p["marker_force_scale"]))
        self._tip_path: deque[tuple[float, float]] = deque(maxlen=int(p["marker_path_length"]))
        self.markers_published = 0
        if p["marker_rate"] > 0 and self._arm.m != 2:
            self.get_logger().info("markers are drawn for planar arms only: none for this arm")
        elif p["marker_rate"] > 0:
            self._pub_markers = self.create_publisher(MarkerArray, "/impact_sim/markers", 10)
            self._marker_timer = self.create_timer(
                1.0 / p["marker_rate"], self.guard.call("marker_timer", self._on_marker_timer)
            )

    def _on_marker_timer(self) -> None:
        """Publish the scene of the current state (:func:`impact_sim.scene.impact_scene`)."""
        s = self._stepper
        r = s.reading()
        path = self._tip_path
        # A tip at rest adds nothing: the path keeps its history instead of copies of one point.
        if path.maxlen and (not path or math.dist(path[-1], r.tip) > PATH_RESOLUTION):
            path.append(r.tip)
        if self._pub_markers.get_subscription_count() == 0:
            return  # nobody draws them: only the path is kept, for a viewer that joins
        wall = s.wall
        specs = impact_scene(
            self._scene_arm.link_points(s.q),
            wall.point,
            wall.normal,
            r.force,
            r.penetration,
            self._tip_path,
            time=self.stamp_ns * 1e-9,
            style=self._scene_style,
        )
        self._pub_markers.publish(self._marker_builder.build(specs, _stamp(self.stamp_ns, Time())))
        self.markers_published += 1

    # --- messages ------------------------------------------------------------------------
    def _init_messages(self) -> None:
        self._msg_joints = JointState()
        self._msg_joints.name = list(self._arm.joint_names)
        self._msg_wrench = WrenchStamped()
        self._msg_wrench.header.frame_id = "world"
        self._msg_contact = ContactState()
        self._msg_contact.header.frame_id = "world"
        self._msg_clock = Clock()

    def _publish(self) -> None:
        """Publish the current state on every output topic, stamped with the sim time."""
        s = self._stepper
        stamp = _stamp(self.stamp_ns, Time())
        r = s.reading()
        joints = self._msg_joints
        joints.header.stamp = stamp
        joints.position = array("d", s.q.tolist())
        joints.velocity = array("d", s.dq.tolist())
        joints.effort = array("d", s.tau.tolist())
        wrench = self._msg_wrench
        wrench.header.stamp = stamp
        if len(r.force) == 3:  # a spatial arm
            force = wrench.wrench.force
            force.x, force.y, force.z = r.force
        else:
            wrench.wrench.force.x, wrench.wrench.force.y = r.force
        contact = self._msg_contact
        contact.header.stamp = stamp
        contact.in_contact = r.in_contact
        contact.penetration = r.penetration
        contact.normal_velocity = r.normal_velocity
        contact.normal_force = r.normal_force
        wall = s.wall
        if len(r.tip) == 3:
            tip, point, normal = contact.tip, contact.wall_point, contact.wall_normal
            tip.x, tip.y, tip.z = r.tip
            point.x, point.y, point.z = wall.point
            normal.x, normal.y, normal.z = wall.normal
        else:
            contact.tip.x, contact.tip.y = r.tip
            contact.wall_point.x, contact.wall_point.y = wall.point
            contact.wall_normal.x, contact.wall_normal.y = wall.normal
        contact.wall_stiffness = wall.stiffness
        peak = s.step_peak()
        contact.peak_penetration = peak.penetration
        contact.peak_penetration_time = peak.time
        contact.peak_force = peak.force
        contact.peak_force_time = peak.force_time
        onset, separation = peak.onset_time, peak.separation_time
        contact.contact_onset_time = onset if onset == onset else -1.0  # NaN: none
        contact.separation_time = separation if separation == separation else -1.0
        contact.diverged = s.diverged
        contact.status = s.status
        contact.dropped_commands = self.dropped_commands
        contact.timeout_steps = self.timeout_steps
        contact.late_steps = self.late_steps
        self._msg_clock.clock = stamp
        # The joint state goes last: a controller answering it has already been sent the wrench
        # of the same instant, so its contact gate sees this step's force, not the previous one
        # (this ordering is what makes lockstep runs repeat exactly).
        self._pub_clock.publish(self._msg_clock)
        self._pub_wrench.publish(wrench)
        self._pub_contact.publish(contact)
        self._pub_joints.publish(joints)
        self.steps_published += 1

    # --- stepping ------------------------------------------------------------------------
    def _advance(self, tau: np.ndarray) -> None:
        """One step with torque τ [N m], then publish."""
        try:
            self._stepper.step(tau)
        except DivergenceError as exc:
            self.get_logger().error(str(exc))
        self._publish()

    def _held_command(self) -> np.ndarray:
        """Realtime: the latest command while younger than command_timeout, else zero."""
        if (
            self._command_stamp_ns < 0
            or self.stamp_ns - self._command_stamp_ns > self._command_timeout_ns
        ):
            self.timeout_steps += 1
            return self._zero
        return self._command

    def _raise_priority(self) -> None:
        """Once, in the thread that runs the timer: SCHED_FIFO at ``realtime_priority``.

        A woken SCHED_FIFO thread preempts every normally scheduled one at once; on a loaded
        machine that is what keeps the timer callback from waiting a whole period for a core.
        """
        priority, self._priority = self._priority, 0
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (OSError, AttributeError) as exc:  # no permission, or not Linux
            self.get_logger().warning(
                f"realtime_priority {priority}: SCHED_FIFO refused ({exc}); normal scheduling"
            )
            return
        self.get_logger().info(f"timer thread runs SCHED_FIFO at priority {priority}")

    def _on_realtime_timer(self) -> None:
        if self._priority:
            self._raise_priority()
        now = time.monotonic()
        skipped, late = self._schedule.tick(now)
        self.late_steps += skipped  # the schedule slipped: those steps are lost, not run
        for is_late in late:
            self.late_steps += int(is_late)
            self._advance(self._held_command())
        rate = self._schedule.achieved_rate(now, self._rate_report_period)
        if rate is not None:
            self.achieved_rate = rate
            self.get_logger().info(
                f"achieved {self.achieved_rate:.1f} steps/s (target "
                f"{1.0 / self._wall_period:.1f}), late steps {self.late_steps}, "
                f"timeout steps {self.timeout_steps}, dropped commands {self.dropped_commands}"
            )

    def _on_lockstep_timer(self) -> None:
        if time.monotonic() - self._published_at > self._lockstep_timeout:
            self.timeout_steps += 1
            self._lockstep_advance(self._zero)

    def _lockstep_advance(self, tau: np.ndarray) -> None:
        self._advance(tau)
        self._published_at = time.monotonic()

    # --- commands ------------------------------------------------------------------------
    def _drop(self, reason: str) -> None:
        self.dropped_commands += 1
        self._last_drop_reason = reason
        self.get_logger().warning(
            f"dropped command ({self.dropped_commands} so far): {reason}",
            throttle_duration_sec=1.0,
        )

    def _on_command(self, msg: JointState) -> None:
        try:
            tau = self._reader.read(msg, "effort")
        except InvalidMessage as exc:
            self._drop(str(exc))
            return
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if stamp_ns > self.stamp_ns:
            self._drop(
                f"stamp {stamp_ns * 1e-9:.6f} s is in the future (state at "
                f"{self.stamp_ns * 1e-9:.6f} s)"
            )
            return
        if self._mode == "lockstep":
            if stamp_ns == self.stamp_ns:
                self._lockstep_advance(tau)
            return  # an answer to an older state: its step was already taken
        if stamp_ns >= self._command_stamp_ns:
            self._command = tau
            self._command_stamp_ns = stamp_ns

    # --- reset ---------------------------------------------------------------------------
    def _on_reset(
        self, request: ResetSimulation.Request, response: ResetSimulation.Response
    ) -> ResetSimulation.Response:
        s = self._stepper
        response.was_diverged = s.diverged
        response.previous_status = s.status
        try:
            wall = s.wall
            if request.move_wall:
                normal = request.wall_normal
                values = [
                    request.wall_point.x,
                    request.wall_point.y,
                    request.wall_point.z,
                    normal.x,
                    normal.y,
                    normal.z,
                ]
                if not all(math.isfinite(v) for v in values):
                    raise ValueError(f"wall point and normal must be finite, got {values}")
                if self._arm.m == 3:  # a spatial arm: any plane
                    wall = wall.moved(tuple(values[:3]), tuple(values[3:]))
                elif abs(normal.z) > 1e-9 * max(1.0, math.hypot(normal.x, normal.y)):
                    raise ValueError(f"wall normal must lie in the arm's plane (z = {normal.z})")
                else:
                    wall = wall.moved(
                        (request.wall_point.x, request.wall_point.y), (normal.x, normal.y)
                    )
            state = request.state
            q = (
                self._initial_q
                if len(state.position) == 0
                else self._reader.read(state, "position")
            )
            dq = self._reader.read(state, "velocity", allow_empty=True)
            q, dq = validate_reset(
                self._arm, wall, q, dq, request.approach_speed, speed_limits=self._speed_limits
            )
            self._check_substep(wall, q)
        except (ValueError, InvalidMessage) as exc:
            response.success = False
            response.message = f"reset refused, nothing changed: {exc}"
            self.get_logger().warning(response.message)
            return response
        s.wall = wall
        s.reset(q, dq)  # the reset state gets a stamp of its own: one step, not integrated
        self._tip_path.clear()
        self._command = self._zero
        self._command_stamp_ns = -1
        if self._mode == "realtime":
            self._schedule.use_slot()
        self._publish()
        self._published_at = time.monotonic()
        response.success = True
        _stamp(self.stamp_ns, response.header.stamp)
        response.header.frame_id = "world"
        response.message = (
            f"reset at t = {self.stamp_ns * 1e-9:.6f} s: q = {q.tolist()} rad, "
            f"dq = {dq.tolist()} rad/s"
        )
        self.get_logger().info(response.message)
        return response


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of the executable (exit code 2 on invalid parameters)."""
    return run_node(SimulatorNode, args)


if __name__ == "__main__":
    sys.exit(main())
