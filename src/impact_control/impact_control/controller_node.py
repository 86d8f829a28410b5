"""ROS 2 node `impact_controller`: the paper's impact control strategy (Section 3) at 1 kHz.

Subscribes ``/joint_states`` (sensor_msgs/JointState) and ``/wall/wrench``
(geometry_msgs/WrenchStamped, force of the wall on the tip); publishes ``/joint_commands``
(sensor_msgs/JointState, torques in ``effort``, ``header.stamp`` = the answered state's stamp)
and ``/impact_controller/state`` (impact_interfaces/ImpactControllerState), one of each per
valid joint state, computed in the state callback. The maths is :class:`~.law.ImpactControlLaw`;
this module only converts messages and keeps counters.

Run-time parameters: ``h1``, ``h2``, ``kd``, ``torque_limit`` (``ros2 param set``; invalid values
are refused with a reason and the old value stays).

Any serial arm (``robot`` = ``paper_3r`` | ``planar_4r`` | ``panda``, or ``urdf_path`` and
``tip_frame``): joint-sized parameters then have the arm's n values and its defaults, a spatial
arm's ``default_normal`` three. ``gravity`` (non-zero) adds gravity compensation G(θ) to the
command. ``command_format`` = ``float64_multi_array`` publishes the torques as
std_msgs/Float64MultiArray on ``command_topic`` (a ros2_control forward effort controller's
``~/commands``) instead of a JointState; ``wrench_topic`` names the F/T wrench input (the force
of the environment on the tip, world frame).

Refused at the door, counted and never fed to the maths: joint states with wrong names or
lengths, non-finite values, positions outside the URDF limits or speeds above
``max_joint_speed`` (``dropped_states``); wrenches that are not finite or exceed
``max_wall_force`` (``dropped_wrenches``). An exception while handling a state (a bug, or an
overflow the checks did not foresee) is caught at the node's edge: that state is answered with
zero torque, counted in ``dropped_states`` and named in the state's ``status``.
Stability of the sampled loop: the torque is held for a control period, and beyond some h1 the
1 kHz loop is unstable (:func:`impact_dynamics.sampled_stability.stable_h1_limit`; 32.6 at the
paper's configuration). The node computes that limit at the last state's configuration every
second and on every gain change, publishes it with the margin h1_limit / h1 in
``/impact_controller/state``, and **warns** (it does not refuse) when h1 is beyond it: the limit
depends on the configuration, which changes while the arm moves, and on the wall's stiffness,
which the controller only assumes (parameter ``wall_stiffness``); refusing a gain on that basis
would refuse valid gains for a softer wall, and a deliberate run beyond the limit is how the
main job shows it.
"""

from __future__ import annotations

import gc
import math
import sys
import time
from array import array
from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from impact_common.guard import CallbackGuard, RateLimitedLog
from impact_common.hot_loop import EXECUTOR_PARAMETER, take_newest
from impact_common.joint_state import InvalidMessage, JointStateReader
from impact_common.params import (
    ParamSpec,
    at_most,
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
from impact_dynamics import paper
from impact_dynamics.sampled_impact import SampledImpactModel
from impact_dynamics.sampled_stability import stable_h1_limit
from impact_interfaces.msg import ImpactControllerState

from .law import ACTIVATIONS, DEFAULT_NORMAL, ContactGate, ControlOutput, ImpactControlLaw

N_JOINTS = 3
COMMAND_FORMATS = ("joint_state", "float64_multi_array")
#: Largest accepted K_D entry [N m s/rad] and h1, h2: far above any useful value, low enough
#: that no torque of the law can overflow.
MAX_KD = 1e6
MAX_SCALE = 1e3

#: Depth-1 best-effort input: only the newest state matters, and a best-effort reader matches
#: both reliable and best-effort publishers.
INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
)
#: Reliable output: matches reliable and best-effort readers. The writer keeps the last 100
#: samples so a reliable recorder that falls briefly behind loses nothing; the simulator's
#: depth-1 reader still sees only the newest command.
OUTPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE
)

#: Parameters changeable while running.
RUNTIME_GAINS = ("kd", "h1", "h2", "torque_limit")

PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "kd",
        list(paper.KD),
        "diagonal of K_D [N m s/rad] (eq. 16, Table 1)",
        read_only=False,
        checks=(length(N_JOINTS), positive, at_most(MAX_KD)),
    ),
    ParamSpec(
        "h1",
        paper.H1,
        "net damping scale (eq. 18)",
        read_only=False,
        checks=(non_negative, at_most(MAX_SCALE)),
    ),
    ParamSpec(
        "h2",
        paper.H2,
        "null damping scale (eq. 19)",
        read_only=False,
        checks=(non_negative, at_most(MAX_SCALE)),
    ),
    ParamSpec(
        "torque_limit",
        [1000.0, 1000.0, 1000.0],
        "per-joint torque limit [N m]; null torque is given up before net torque",
        read_only=False,
        checks=(length(N_JOINTS), positive),
    ),
    ParamSpec(
        "activation",
        "on_contact",
        "on_contact: zero torque until the wall force exceeds contact_force_threshold, free "
        "again after release_time out of contact; always: control from the first state",
        checks=(one_of(*ACTIVATIONS),),
    ),
    ParamSpec(
        "contact_force_threshold",
        1.0,
        "wall force magnitude that means contact [N]",
        checks=(non_negative,),
    ),
    ParamSpec(
        "release_time",
        0.05,
        "time out of contact before control stops, in state-stamp time [s]",
        checks=(non_negative,),
    ),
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
    ParamSpec("command_topic", "/joint_commands", "topic of the torque command"),
    ParamSpec("wrench_topic", "/wall/wrench", "WrenchStamped of the wall's force on the tip"),
)

#: Chosen with the arm, before the other parameters (impact_common.robot_params).
ARM_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "gravity",
        [0.0, 0.0, 0.0],
        "gravity in world [m/s^2]; non-zero adds gravity compensation G(q) to the command",
        checks=(length(3), finite),
    ),
)

#: Parameters that change the stability limit of the sampled loop.
STABILITY_INPUTS = ("kd", "h1", "h2", "wall_stiffness", "control_period")
#: Steady-clock seconds between two stability checks.
STABILITY_CHECK_PERIOD = 1.0
#: The periodic check reuses the last limit while no joint moved more than this [rad].
STABILITY_REUSE_ANGLE = 1e-3


STATUS_OK = "ok"
STATUS_DAMPED = "damped pseudoinverse (near singular)"
STATUS_TIMEOUT = "state timeout: zero torque, waiting for joint states"
STATUS_ERROR = "internal error, zero torque for this state"


class ImpactControllerNode(Node):
    """The ``impact_controller`` node (see the module docstring for topics and parameters).

    Args:
        node_kwargs: forwarded to :class:`rclpy.node.Node` (``context=``,
            ``parameter_overrides=``, ...).

    Raises:
        impact_common.params.ParameterConfigError: invalid start parameters.
    """

    def __init__(self, **node_kwargs: object) -> None:
        super().__init__("impact_controller", **node_kwargs)
        loaded, arm_values = declare_robot(self, ARM_PARAMETERS, gravity_name="gravity")
        self.arm = loaded.arm
        desc = loaded.description
        values = declare_parameters(
            self,
            for_arm(
                PARAMETERS,
                loaded,
                {
                    "kd": (list(desc.kd), length, self.arm.n),
                    "torque_limit": (self.arm.effort_limits.tolist(), length, self.arm.n),
                    "default_normal": (list(desc.wall_normal), length, self.arm.m),
                },
            ),
        )
        values.update(arm_values)
        self.law = ImpactControlLaw(
            self.arm,
            kd=values["kd"],
            h1=values["h1"],
            h2=values["h2"],
            torque_limit=values["torque_limit"],
        )
        self.gate = ContactGate(
            values["activation"], values["contact_force_threshold"], values["release_time"]
        )
        speed = self.arm.speed_limits(values["max_joint_speed"])
        self.reader = JointStateReader(
            self.arm.joint_names,
            bounds={
                "position": (self.arm.lower_limits, self.arm.upper_limits),
                "velocity": (-speed, speed),
            },
        )
        self._bounds = tuple(
            zip(
                self.arm.lower_limits.tolist(),
                self.arm.upper_limits.tolist(),
                speed.tolist(),
                strict=True,
            )
        )
        self.max_wall_force = float(values["max_wall_force"])
        self.guard = CallbackGuard(self.get_logger())
        self._log = RateLimitedLog(self.get_logger())
        self.state_timeout = float(values["state_timeout"])
        n = math.hypot(*values["default_normal"])
        self.normal: tuple[float, ...] = tuple(v / n for v in values["default_normal"])
        self.wall_stiffness = float(values["wall_stiffness"])
        self.control_period = float(values["control_period"])
        self.h1_stable_limit = math.nan
        self._last_q: np.ndarray | None = None
        self._stability_q: np.ndarray | None = None
        self.in_contact = False
        self.commands_sent = 0
        self.dropped_states = 0
        self.dropped_wrenches = 0
        self.last_output: ControlOutput | None = None
        self._last_valid = time.monotonic()
        self._timed_out = False
        self._axes = self.arm.task_axes

        self._command = JointState()
        self._command.name = list(self.arm.joint_names)
        self._zero = array("d", [0.0] * self.arm.n)
        self._names = list(self.arm.joint_names)
        self._state_msg = ImpactControllerState()
        self._state_msg.header.frame_id = "world"

        self.add_post_set_parameters_callback(
            self.guard.call("parameters", self._apply_parameters)
        )
        self._multi_array = values["command_format"] == "float64_multi_array"
        self._multi_msg = Float64MultiArray()
        self.command_pub = self.create_publisher(
            Float64MultiArray if self._multi_array else JointState,
            values["command_topic"],
            OUTPUT_QOS,
        )
        self.state_pub = self.create_publisher(
            ImpactControllerState, "/impact_controller/state", OUTPUT_QOS
        )
        # The wrench is taken inside the state callback (and by the timeout timer), not by the
        # executor: a subscription of its own in the wait set cost one more executor wake-up per
        # 1 ms cycle (the simulator publishes the wrench just before the state). It lives on a
        # hidden helper node that no executor spins.
        self._wrench_node = Node(
            f"_{self.get_name()}_wrench",
            namespace=self.get_namespace(),
            context=self.context,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self._wrench_sub = self._wrench_node.create_subscription(
            WrenchStamped, values["wrench_topic"], self._on_wrench, INPUT_QOS
        )
        self.create_subscription(
            JointState,
            "/joint_states",
            self.guard.message("joint_states", self._on_state, self._answer_failed_state),
            INPUT_QOS,
        )
        self.create_timer(
            min(0.1, self.state_timeout / 2.0),
            self.guard.call("timeout_timer", self._on_timer),
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        self.create_timer(
            STABILITY_CHECK_PERIOD,
            self.guard.call("stability_timer", self.check_stability),
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        self.get_logger().info(
            f"impact control: kd={list(self.law.kd)} h1={self.law.h1} h2={self.law.h2} "
            f"torque_limit={list(self.law.torque_limit)} activation={values['activation']}"
        )

    # --- parameters ----------------------------------------------------------------------
    def _apply_parameters(self, params: list[Parameter]) -> None:
        """Apply accepted run-time gains (validated by the on-set callback before this)."""
        gains = {p.name: p.value for p in params if p.name in RUNTIME_GAINS}
        if gains:
            self.law.set_gains(**gains)
            self.get_logger().info(f"gains changed: {gains}")
        for p in params:
            if p.name in ("wall_stiffness", "control_period"):
                setattr(self, p.name, float(p.value))
        if any(p.name in STABILITY_INPUTS for p in params):
            self.check_stability(force=True)

    # --- stability of the sampled loop ---------------------------------------------------
    def check_stability(self, *, force: bool = False) -> None:
        """The h1 limit of the sampled loop at the last state's configuration (module
        docstring); a warning when h1 is beyond it. Nothing before the first state.

        The limit costs a few ms (a bisection of matrix exponentials) on the thread that
        serves the 1 kHz loop, so the periodic check skips it while the configuration stayed
        within :data:`STABILITY_REUSE_ANGLE` of the last one and the inputs did not change
        (``force``: a gain change)."""
        q = self._last_q
        if q is None:
            return
        checked = self._stability_q
        if (
            not force
            and checked is not None
            and float(np.max(np.abs(q - checked))) < STABILITY_REUSE_ANGLE
        ):
            return
        self._stability_q = q.copy()
        law = self.law
        try:
            model = SampledImpactModel.from_arm(
                self.arm,
                q,
                tuple(-v for v in self.normal),
                law.kd,
                h1=law.h1,
                h2=law.h2,
                wall_stiffness=self.wall_stiffness,
                period=self.control_period,
            )
            self.h1_stable_limit = stable_h1_limit(model, tolerance=1e-4).h1_limit
        except ValueError:  # singular configuration: no limit to state
            self.h1_stable_limit = math.nan
            return
        if law.h1 > self.h1_stable_limit:
            self._log.warn(
                "stability",
                f"h1 = {law.h1:g} is beyond the stable limit {self.h1_stable_limit:.4g} of the "
                f"sampled loop here (control_period {self.control_period:g} s, wall_stiffness "
                f"{self.wall_stiffness:g} N/m, h2 = {law.h2:g}): in contact the held torque "
                "makes the loop oscillate and grow",
            )

    # --- input ---------------------------------------------------------------------------
    def _on_wrench(self, msg: WrenchStamped) -> None:
        f = msg.wrench.force
        fx, fy, fz = f.x, f.y, f.z
        magnitude = math.sqrt(fx * fx + fy * fy + fz * fz)  # inf when a component overflows
        if not magnitude <= self.max_wall_force:  # also NaN
            self.dropped_wrenches += 1
            self._log.warn(
                "wrench",
                f"dropped wrench ({self.dropped_wrenches} so far): force ({fx}, {fy}, {fz}) N "
                f"is not finite or above max_wall_force = {self.max_wall_force:g} N",
            )
            return
        self.in_contact = self.gate.in_contact(magnitude)
        if self.in_contact and self.arm.m == 3:
            if magnitude > 1e-12:
                self.normal = (fx / magnitude, fy / magnitude, fz / magnitude)
        elif self.in_contact:
            axes = (fx, fy, fz)
            n0, n1 = axes[self._axes[0]], axes[self._axes[1]]
            norm = math.hypot(n0, n1)
            if norm > 1e-12:
                self.normal = (n0 / norm, n1 / norm)

    def _read_state(self, msg: JointState) -> tuple[np.ndarray, Sequence[float]]:
        """θ [rad] as the float64 array Pinocchio needs and θ̇ [rad/s], in model order.

        Fast path for what the simulator sends (names in model order, n values inside the
        position limits and below the speed limits): the message's own array.array fields.
        Anything else goes through the :class:`JointStateReader`, which reorders names or
        raises with the reason (NaN fails every comparison, so it never takes the fast path).

        Raises:
            InvalidMessage: the state must be dropped.
        """
        position, velocity = msg.position, msg.velocity
        if (
            msg.name == self._names
            and len(position) == self.arm.n
            and len(velocity) == self.arm.n
            and all(
                lo <= p <= hi and -vmax <= v <= vmax
                for p, v, (lo, hi, vmax) in zip(position, velocity, self._bounds, strict=True)
            )
        ):
            return np.array(position, dtype=float), velocity
        return self.reader.read(msg, "position"), self.reader.read(msg, "velocity").tolist()

    def _take_wrench(self) -> None:
        """Apply the newest wrench waiting in the (depth-1) wrench queue, if any."""
        wrench = take_newest(self._wrench_sub)
        if wrench is not None:
            self._on_wrench(wrench)

    def _on_state(self, msg: JointState) -> None:
        received = time.perf_counter()
        self._take_wrench()
        try:
            q, dq = self._read_state(msg)
        except InvalidMessage as exc:
            self.dropped_states += 1
            self._log.warn("state", f"dropped joint state ({self.dropped_states} so far): {exc}")
            return
        self._last_valid = time.monotonic()
        self._timed_out = False
        self._last_q = q
        stamp = msg.header.stamp
        active = self.gate.update(self.in_contact, stamp.sec + 1e-9 * stamp.nanosec)
        out = self.law.compute(q, dq, self.normal)
        command = self._command
        command.header.stamp = stamp
        command.effort = array("d", out.tau_command) if active else self._zero
        self._send(command)
        self.commands_sent += 1
        self.last_output = out
        self._publish_state(stamp, out, active, time.perf_counter() - received)

    def _answer_failed_state(self, msg: JointState, reason: str) -> None:
        """The safe answer to a state whose handling raised: zero torque for its stamp, counted
        in ``dropped_states``, the reason in the state's ``status``."""
        self.dropped_states += 1
        command = self._command
        command.header.stamp = msg.header.stamp
        command.effort = self._zero
        self._send(command)
        self.commands_sent += 1
        self._publish_state(msg.header.stamp, None, False, 0.0, f"{STATUS_ERROR}: {reason}")

    def _send(self, command: JointState) -> None:
        """Publish the command in the configured ``command_format``."""
        if self._multi_array:
            self._multi_msg.data = command.effort
            self.command_pub.publish(self._multi_msg)
        else:
            self.command_pub.publish(command)

    def _publish_state(
        self,
        stamp: object,
        out: ControlOutput | None,
        active: bool,
        latency: float,
        status: str = STATUS_TIMEOUT,
    ) -> None:
        """Fill the reused ImpactControllerState message and publish it."""
        state = self._state_msg
        state.header.stamp = stamp
        state.active = active
        state.in_contact = self.in_contact
        if out is not None:
            sat = out.saturation
            state.tau_net = array("d", out.tau_net)
            state.tau_null = array("d", out.tau_null)
            state.tau_command = array("d", out.tau_command) if active else self._zero
            state.saturated = sat.saturated
            state.clamped = list(sat.clamped)
            state.null_scale = sat.null_scale
            state.net_scale = sat.net_scale
            state.damped_pseudoinverse = out.damped
            normal = state.contact_normal
            normal3 = [0.0, 0.0, 0.0]
            for axis, value in zip(self._axes, out.normal, strict=True):
                normal3[axis] = value
            normal.x, normal.y, normal.z = normal3
            # exactly singular: cond = inf; publish the largest finite float, never inf/NaN
            cond = out.condition
            state.condition = cond if math.isfinite(cond) else sys.float_info.max
            state.a_x = out.a_x
            state.effective_mass = out.effective_mass
            state.effective_mass_locked = out.effective_mass_locked
            limit = self.h1_stable_limit
            known = math.isfinite(limit)
            state.h1_stable_limit = limit if known else -1.0
            state.stability_margin = (
                (limit / self.law.h1 if self.law.h1 > 0 else -1.0) if known else -1.0
            )
            state.compute_time = out.compute_time
            state.latency = latency
            state.status = STATUS_DAMPED if out.damped else STATUS_OK
        else:
            # a timeout or a failed cycle: nothing of the last cycle is reported
            fresh = ImpactControllerState()
            fresh.header = state.header
            fresh.in_contact = self.in_contact
            fresh.tau_command = self._zero
            fresh.status = status
            state = fresh
        state.commands_sent = self.commands_sent
        state.dropped_states = self.dropped_states
        state.dropped_wrenches = self.dropped_wrenches
        self.state_pub.publish(state)

    def _on_timer(self) -> None:
        self._take_wrench()  # keeps in_contact and the counters current between states
        self._check_timeout()

    def destroy_node(self) -> None:
        """Destroy the helper node too."""
        self._wrench_node.destroy_node()
        super().destroy_node()

    def _check_timeout(self) -> None:
        if self._timed_out or time.monotonic() - self._last_valid < self.state_timeout:
            return
        self._timed_out = True
        self.gate.reset()
        command = self._command
        # keeps the stamp of the last answered state (0 before any): a stamp of the node's clock
        # (wall time unless use_sim_time) lies in the simulator's future and was dropped there
        command.effort = self._zero
        self._send(command)
        self.commands_sent += 1
        self._publish_state(command.header.stamp, None, False, 0.0)
        self.get_logger().warning(
            f"no valid joint state for {self.state_timeout} s: published zero torque, waiting"
        )


def _make_node() -> ImpactControllerNode:
    """The node, then ``gc.freeze()``: the objects alive after start-up (modules, Pinocchio,
    rclpy) move to the permanent generation, so the collector's full passes in the 1 kHz loop
    scan only what the loop allocated instead of every object of the process."""
    node = ImpactControllerNode()
    gc.freeze()
    return node


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``impact_controller`` executable.

    Served by :class:`impact_common.hot_loop.HotLoop` (``executor:=single_threaded`` for
    rclpy's SingleThreadedExecutor); not by ``rclpy.experimental.EventsExecutor``, which answers
    no service call in this rclpy (bench/README.md, "Executors not used").
    """
    return run_node(_make_node, args)


if __name__ == "__main__":
    sys.exit(main())
