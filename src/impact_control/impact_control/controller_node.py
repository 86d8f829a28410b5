"""ROS 2 node `impact_controller`: the paper's impact control strategy (Section 3) at 1 kHz.

Subscribes ``/joint_states`` (sensor_msgs/JointState) and ``/wall/wrench``
(geometry_msgs/WrenchStamped, force of the wall on the tip); publishes ``/joint_commands``
(sensor_msgs/JointState, torques in ``effort``, ``header.stamp`` = the answered state's stamp)
and ``/impact_controller/state`` (impact_interfaces/ImpactControllerState), one of each per
valid joint state, computed in the state callback. The maths is :class:`~.law.ImpactControlLaw`;
this module only converts messages and keeps counters.

Run-time parameters: ``h1``, ``h2``, ``kd``, ``torque_limit`` (``ros2 param set``; invalid values
are refused with a reason and the old value stays).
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

from impact_common.hot_loop import EXECUTOR_PARAMETER, take_newest
from impact_common.joint_state import InvalidMessage, JointStateReader
from impact_common.params import (
    ParamSpec,
    declare_parameters,
    finite,
    length,
    non_negative,
    one_of,
    positive,
)
from impact_common.spin import run_node
from impact_dynamics import ArmModel
from impact_interfaces.msg import ImpactControllerState

from .law import ACTIVATIONS, DEFAULT_NORMAL, ContactGate, ControlOutput, ImpactControlLaw

N_JOINTS = 3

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
        [200.0, 150.0, 100.0],
        "diagonal of K_D [N m s/rad] (eq. 16, Table 1)",
        read_only=False,
        checks=(length(N_JOINTS), positive),
    ),
    ParamSpec("h1", 1.0, "net damping scale (eq. 18)", read_only=False, checks=(non_negative,)),
    ParamSpec("h2", 1.0, "null damping scale (eq. 19)", read_only=False, checks=(non_negative,)),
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
        checks=(length(2), finite, lambda v: None if math.hypot(*v) > 1e-9 else "must be != 0"),
    ),
    ParamSpec("urdf_path", "", "arm URDF; empty for the paper's arm (impact_dynamics)"),
    EXECUTOR_PARAMETER,
)

#: Seconds between two identical warnings about dropped input.
WARN_PERIOD = 2.0


STATUS_OK = "ok"
STATUS_DAMPED = "damped pseudoinverse (near singular)"
STATUS_TIMEOUT = "state timeout: zero torque, waiting for joint states"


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
        values = declare_parameters(self, PARAMETERS)
        self.arm = ArmModel(values["urdf_path"] or None)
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
        self.reader = JointStateReader(self.arm.joint_names)
        self.state_timeout = float(values["state_timeout"])
        n = math.hypot(*values["default_normal"])
        self.normal: tuple[float, float] = (
            values["default_normal"][0] / n,
            values["default_normal"][1] / n,
        )
        self.in_contact = False
        self.commands_sent = 0
        self.dropped_states = 0
        self.dropped_wrenches = 0
        self.last_output: ControlOutput | None = None
        self._last_valid = time.monotonic()
        self._timed_out = False
        self._last_warn: dict[str, float] = {}
        self._axes = self.arm.task_axes

        self._command = JointState()
        self._command.name = list(self.arm.joint_names)
        self._zero = array("d", [0.0] * self.arm.n)
        self._names = list(self.arm.joint_names)
        self._state_msg = ImpactControllerState()
        self._state_msg.header.frame_id = "world"

        self.add_post_set_parameters_callback(self._apply_parameters)
        self.command_pub = self.create_publisher(JointState, "/joint_commands", OUTPUT_QOS)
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
            WrenchStamped, "/wall/wrench", self._on_wrench, INPUT_QOS
        )
        self.create_subscription(JointState, "/joint_states", self._on_state, INPUT_QOS)
        self.create_timer(
            min(0.1, self.state_timeout / 2.0),
            self._on_timer,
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

    # --- input ---------------------------------------------------------------------------
    def _warn(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn.get(key, -math.inf) >= WARN_PERIOD:
            self._last_warn[key] = now
            self.get_logger().warning(text)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        f = msg.wrench.force
        fx, fy, fz = f.x, f.y, f.z
        magnitude = math.sqrt(fx * fx + fy * fy + fz * fz)  # inf when a component overflows
        if not math.isfinite(magnitude):
            self.dropped_wrenches += 1
            self._warn("wrench", f"dropped wrench with non-finite force ({fx}, {fy}, {fz})")
            return
        self.in_contact = self.gate.in_contact(magnitude)
        if self.in_contact:
            axes = (fx, fy, fz)
            n0, n1 = axes[self._axes[0]], axes[self._axes[1]]
            norm = math.hypot(n0, n1)
            if norm > 1e-12:
                self.normal = (n0 / norm, n1 / norm)

    def _read_state(self, msg: JointState) -> tuple[np.ndarray, Sequence[float]]:
        """θ [rad] as the float64 array Pinocchio needs and θ̇ [rad/s], in model order.

        Fast path for what the simulator sends (names in model order, n finite values): the
        message's own array.array fields, one finiteness check on their sum (finite exactly
        when every term is, overflow aside). Anything else goes through the
        :class:`JointStateReader`, which reorders names or raises with the reason.

        Raises:
            InvalidMessage: the state must be dropped.
        """
        position, velocity = msg.position, msg.velocity
        if (
            msg.name == self._names
            and len(position) == self.arm.n
            and len(velocity) == self.arm.n
            and math.isfinite(sum(position) + sum(velocity))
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
            self._warn("state", f"dropped joint state: {exc}")
            return
        self._last_valid = time.monotonic()
        self._timed_out = False
        stamp = msg.header.stamp
        active = self.gate.update(self.in_contact, stamp.sec + 1e-9 * stamp.nanosec)
        out = self.law.compute(q, dq, self.normal)
        command = self._command
        command.header.stamp = stamp
        command.effort = array("d", out.tau_command) if active else self._zero
        self.command_pub.publish(command)
        self.commands_sent += 1
        self.last_output = out
        self._publish_state(stamp, out, active, time.perf_counter() - received)

    def _publish_state(
        self, stamp: object, out: ControlOutput | None, active: bool, latency: float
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
            normal3[self._axes[0]], normal3[self._axes[1]] = out.normal
            normal.x, normal.y, normal.z = normal3
            # exactly singular: cond = inf; publish the largest finite float, never inf/NaN
            cond = out.condition
            state.condition = cond if math.isfinite(cond) else sys.float_info.max
            state.a_x = out.a_x
            state.effective_mass = out.effective_mass
            state.effective_mass_locked = out.effective_mass_locked
            state.compute_time = out.compute_time
            state.latency = latency
            state.status = STATUS_DAMPED if out.damped else STATUS_OK
        else:
            # a timeout: no cycle ran, so nothing of the last one is reported
            fresh = ImpactControllerState()
            fresh.header = state.header
            fresh.in_contact = self.in_contact
            fresh.tau_command = self._zero
            fresh.status = STATUS_TIMEOUT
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
        self.command_pub.publish(command)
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
    rclpy's SingleThreadedExecutor). Not ``rclpy.experimental.EventsExecutor``: in this rclpy
    (7.1.x wheels) it answers no service call, so ``ros2 param set`` would hang, and in
    bench/bench_system.py an echo node spun by it answered no message while using a core.
    """
    return run_node(_make_node, args)


if __name__ == "__main__":
    sys.exit(main())
