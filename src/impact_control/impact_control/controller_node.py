"""ROS 2 node `impact_controller`: the paper's impact control strategy (Section 3) at 1 kHz.

Subscribes ``/joint_states`` (sensor_msgs/JointState) and ``/wall/wrench``
(geometry_msgs/WrenchStamped, force of the wall on the tip); publishes ``/joint_commands``
(sensor_msgs/JointState, torques in ``effort``, ``header.stamp`` = the answered state's stamp)
and ``/impact_controller/state`` (impact_interfaces/ImpactControllerState), one of each per
valid joint state, computed in the state callback. The maths is :class:`~.law.ImpactControlLaw`;
this module only converts messages and keeps counters.

Parameters: :mod:`.controller_params` (run-time: ``kd``, ``h1``, ``h2``, ``torque_limit``,
``activation``). G(θ) (``gravity``) is sent with every answered state, whatever the gate says.

Refused at the door, counted and never fed to the maths: joint states with wrong names or
lengths, non-finite values, positions outside the URDF limits or speeds above
``max_joint_speed`` (``dropped_states``); wrenches that are not finite or exceed
``max_wall_force`` (``dropped_wrenches``). An exception while handling a state (a bug, or an
overflow the checks did not foresee) is caught at the node's edge: that state is answered with
zero torque, counted in ``dropped_states`` and named in the state's ``status``.
Stability of the sampled loop: the node computes the largest stable h1 at the last state's
configuration every second and on every gain change, publishes it with the margin in
``/impact_controller/state``, and warns (it does not refuse) when h1 is beyond it
(:mod:`.controller_stability`).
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
from impact_common.hot_loop import take_newest
from impact_common.hot_path import HotPath
from impact_common.joint_state import InvalidMessage, JointStateReader
from impact_common.params import declare_parameters
from impact_common.robot_params import declare_robot
from impact_common.spin import run_node
from impact_interfaces.msg import ImpactControllerState

from .controller_params import (
    ARM_PARAMETERS,
    RUNTIME_GAINS,
    STABILITY_INPUTS,
    controller_parameters,
)
from .controller_stability import SampledLoopCheck
from .law import ContactGate, ControlOutput, ImpactControlLaw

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

#: Steady-clock seconds between two stability checks of the sampled loop.
STABILITY_CHECK_PERIOD = 1.0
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
        values = declare_parameters(self, controller_parameters(loaded))
        values.update(arm_values)
        self.law = ImpactControlLaw(self.arm, **{name: values[name] for name in RUNTIME_GAINS})
        self.gate = ContactGate(
            values["activation"], values["contact_force_threshold"], values["release_time"]
        )
        speed = self.arm.speed_limits(values["max_joint_speed"])
        lower, upper = self.arm.lower_limits, self.arm.upper_limits
        self.reader = JointStateReader(
            self.arm.joint_names, bounds={"position": (lower, upper), "velocity": (-speed, speed)}
        )
        self._bounds = tuple(zip(lower.tolist(), upper.tolist(), speed.tolist(), strict=True))
        self.max_wall_force = float(values["max_wall_force"])
        self.guard = CallbackGuard(self.get_logger())
        self._log = RateLimitedLog(self.get_logger())
        self.state_timeout = float(values["state_timeout"])
        n = math.hypot(*values["default_normal"])
        self.normal: tuple[float, ...] = tuple(v / n for v in values["default_normal"])
        self.stability = SampledLoopCheck(
            self.arm, values["wall_stiffness"], values["control_period"]
        )
        self.h1_stable_limit = math.nan
        self._last_q: np.ndarray | None = None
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

        self.add_post_set_parameters_callback(self.guard.call("parameters", self._apply_parameters))
        self._multi_array = values["command_format"] == "float64_multi_array"
        self._multi_msg = Float64MultiArray()
        self.command_pub = self.create_publisher(
            Float64MultiArray if self._multi_array else JointState,
            values["command_topic"],
            OUTPUT_QOS,
        )
        self.state_pub = self.create_publisher(ImpactControllerState, "~/state", OUTPUT_QOS)
        # The joint states are served by a thread of the node's own (impact_common.hot_path),
        # whatever executor spins the node. The wrench is taken inside the state callback (and
        # by the timeout timer), not waited on: a wake-up of its own per 1 ms cycle would cost
        # more (the simulator publishes the wrench just before the state).
        self.hot_path = HotPath(self)
        self._wrench_sub = self.hot_path.side_input(
            WrenchStamped, values["wrench_topic"], INPUT_QOS
        )
        self.hot_path.subscribe(
            JointState,
            "joint_states",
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
        self.hot_path.start()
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
                setattr(self.stability, p.name, float(p.value))
            if p.name == "activation":  # one reference store: the hot path sees old or new
                self.gate = self.gate.with_activation(str(p.value))
        if any(p.name in STABILITY_INPUTS for p in params):
            self.check_stability(force=True)

    # --- stability of the sampled loop ---------------------------------------------------
    def check_stability(self, *, force: bool = False) -> None:
        """The h1 limit of the sampled loop at the last state's configuration, a warning when
        h1 is beyond it (:meth:`.SampledLoopCheck.update`; ``force``: a gain change). Nothing
        before the first state."""
        q = self._last_q
        if q is None:
            return
        warning = self.stability.update(q, self.law, self.normal, force=force)
        self.h1_stable_limit = self.stability.h1_limit
        if warning is not None:
            self._log.warn("stability", warning)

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
        if self.in_contact:  # the wall's normal: the force's direction in the task axes
            xyz = (fx, fy, fz)
            components = [xyz[a] for a in self._axes]
            norm = math.sqrt(sum(c * c for c in components))
            if norm > 1e-12:
                self.normal = tuple(c / norm for c in components)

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
        command.effort = array("d", out.command(active))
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
        """Fill the reused ImpactControllerState message and publish it (``out``: the cycle
        :meth:`_on_state` just answered, its command the array in ``self._command``)."""
        state = self._state_msg
        state.header.stamp = stamp
        state.active = active
        state.in_contact = self.in_contact
        if out is not None:
            sat = out.saturation
            state.tau_net = array("d", out.tau_net)
            state.tau_null = array("d", out.tau_null)
            state.tau_command = self._command.effort  # the array just sent (_on_state)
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
            # REP 117: NaN before the limit is known (or at a singular state), +inf for none
            limit = self.h1_stable_limit
            state.h1_stable_limit = limit
            state.stability_margin = limit / self.law.h1 if self.law.h1 > 0 else math.inf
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
        """Stop the hot-path thread (and its helper node) first."""
        self.hot_path.stop()
        super().destroy_node()

    def _check_timeout(self) -> None:
        if self._timed_out or time.monotonic() - self._last_valid < self.state_timeout:
            return
        self._timed_out = True
        # The gate is left alone: it follows the states' stamps (a reset's going back starts it
        # over). The stamp stays the last answered state's (0 before any): one of the node's
        # clock (wall time unless use_sim_time) lies in the simulator's future, dropped there.
        command = self._command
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
