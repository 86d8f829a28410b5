"""ROS 2 node `impact_sim`: the paper's ROBSIM, the 3-DOF arm hitting a spring wall at 1 kHz.

Thin plumbing around :class:`impact_sim.stepper.Stepper`: topics, the reset service and the two
stepping modes. The parameters and QoS are declared in :mod:`impact_sim.simulator_params`, the
checks of a reset state in :mod:`impact_sim.reset`.

Topics (published every step, QoS reliable, depth 1): ``/joint_states`` (position [rad],
velocity [rad/s], effort = applied torque [N m]), ``/wall/wrench`` (the wall's force on the tip,
frame ``world``), ``/impact_sim/contact`` (ContactState), ``/clock`` (sim time from 0).
Subscribes ``/joint_commands`` (torques in effort, stamp = stamp of the state answered).
Services ``/impact_sim/reset`` (ResetSimulation), ``/impact_sim/run`` (RunSimulation, lockstep).

Refused, counted in ``dropped_commands`` (ContactState) and never applied: commands with wrong
names or lengths, non-finite torques, torques above the URDF's effort limits, stamps in the
future. Resets outside the joint limits, above ``max_joint_speed``, with the tip inside the wall
or a wall point beyond ±1e6 m are refused with the reason and change nothing. An exception
while handling a command, a reset or a timer is caught at the node's edge (the command is
dropped and counted; the reset answers ``success = false``), logged, and the node keeps running.
For viewers (RViz, Foxglove): ``/robot_description`` (the URDF, latched) and
``/impact_sim/markers`` from a wall-clock timer, never from the step (:mod:`.viewer_topics`).

Modes:

- ``realtime``: a wall-clock timer keeps ``steps = elapsed × real_time_factor / period``,
  catching up missed steps (each counted as late when run more than a period after it was due);
  the latest command is held while its stamp is younger than ``command_timeout`` (sim time).
  ``realtime_priority`` > 0 puts the thread running the timer under SCHED_FIFO (opt-in).
- ``lockstep``: state k is published, the first command stamped with state k triggers the
  step k → k+1 — never anything else: a command is waited for however late. A wait longer
  than ``lockstep_timeout`` (wall clock) is reported as a stall (a warning, ``stalls`` in
  ContactState), the joint state is sent again (a lost command is asked for anew; recorders
  see that state twice) and the wait goes on. The simulation runs on demand
  (:mod:`.lockstep`): paused at start (unless ``start_run_duration`` > 0), for
  ``reset_run_duration`` (or the request's ``run_duration``) after a reset, and as asked by
  ``/impact_sim/run`` (RunSimulation: a number of steps, a sim duration, or up to a sim
  time); ContactState's ``paused`` marks the state a run ends at. Paused, it publishes
  nothing and costs no CPU.

The command subscription is served by a thread of the node's own
(:mod:`impact_common.hot_path`), every callback under the guard's lock: the lockstep
hand-over is as fast, and its result the same, under any executor.

Any serial arm (``robot`` = ``paper_3r`` | ``planar_4r`` | ``panda``, or ``urdf_path`` and
``tip_frame``): ``initial_position_deg`` then has the arm's n values (default: its nominal
configuration), and a spatial arm's ``wall_point`` / ``wall_normal`` three (a plane of any point
and normal; default: the robot's, the Panda's table at (0.5, 0, 0.2) m facing +z). Messages keep
their fields: for a spatial arm the tip, wall point and normal and the wrench carry z too, and a
reset may move the wall to any 3-D plane.
"""

from __future__ import annotations

import sys
import time
from array import array
from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from impact_common.guard import CallbackGuard
from impact_common.hot_path import HotPath
from impact_common.joint_state import InvalidMessage, JointStateReader
from impact_common.params import ParameterConfigError
from impact_common.spin import run_node
from impact_dynamics import inverse_task_mass
from impact_interfaces.msg import ContactState
from impact_interfaces.srv import ResetSimulation, RunSimulation

from .contact import Wall, check_substep
from .lockstep import LockstepRun, steps_for
from .realtime_schedule import RealtimeSchedule
from .reset import moved_wall, validate_reset
from .simulator_lockstep import LockstepMode, write_stamp
from .simulator_params import OUTPUT_QOS, command_qos, declare_simulator_parameters, stepper_of
from .simulator_realtime import RealtimeMode
from .stepper import DivergenceError, Stepper
from .viewer_topics import ViewerTopics


class SimulatorNode(RealtimeMode, LockstepMode, Node):
    """The `impact_sim` node (see the module docstring for its interface).

    Args:
        node_kwargs: forwarded to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``).

    Raises:
        ParameterConfigError: invalid start parameters.
    """

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("impact_sim", **node_kwargs)
        loaded, p = declare_simulator_parameters(self)
        try:
            self._arm = loaded.arm
            self._stepper = stepper_of(self._arm, p)
            wall = self._stepper.wall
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

        self._pub_joints = self.create_publisher(JointState, "joint_states", OUTPUT_QOS)
        self._pub_wrench = self.create_publisher(WrenchStamped, "wall/wrench", OUTPUT_QOS)
        self._pub_contact = self.create_publisher(ContactState, "~/contact", OUTPUT_QOS)
        # /clock global (the sim-time convention); one simulator of a graph owns it
        self._pub_clock = (
            self.create_publisher(Clock, "/clock", OUTPUT_QOS) if p["publish_clock"] else None
        )
        self._world_frame = p["frame_prefix"] + "world"
        # served by a thread of the node's own, whatever executor spins the node
        self.hot_path = HotPath(self)
        self.hot_path.subscribe(
            JointState,
            "joint_commands",
            self.guard.message(
                "joint_commands", self._on_command, lambda _msg, reason: self._drop(reason)
            ),
            command_qos(p["command_reliability"]),
        )
        self.create_service(ResetSimulation, "~/reset", self.guard.service("reset", self._on_reset))
        self.create_service(RunSimulation, "~/run", self.guard.service("run", self._on_run))
        self._lockstep = LockstepRun(p["lockstep_timeout"])
        self._reset_run_duration = float(p["reset_run_duration"])
        if self._mode == "lockstep":
            try:
                start = steps_for(self._period_ns, 0, duration=p["start_run_duration"])
            except ValueError as exc:
                raise ParameterConfigError(f"invalid start_run_duration: {exc}") from exc
            self._lockstep.run_until(start, 0, time.monotonic())
        self._init_messages()

        #: robot_description, /tf_static, /tf and the markers (impact_sim.viewer_topics)
        self.viewer = ViewerTopics(
            self, self._arm, self._stepper, self.guard, lambda: self.stamp_ns, p
        )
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
            self._lockstep.new_state(0, time.monotonic())
            self.create_timer(
                self._lockstep_timeout, self.guard.call("lockstep_timer", self._on_lockstep_timer)
            )
        self.hot_path.start()
        self.get_logger().info(
            f"{self._mode} simulation, {self._stepper.n_substeps} RK4 substeps of "
            f"{self._stepper.substep * 1e3:.3g} ms per {p['publish_period'] * 1e3:.3g} ms step, "
            f"wall {wall.model} K_e = {wall.stiffness:g} N/m at {list(wall.point)} "
            f"normal {list(wall.normal)}; parameters {p}"
        )

    def destroy_node(self) -> None:
        """Stop the hot-path thread (and its helper node) first."""
        self.hot_path.stop()
        super().destroy_node()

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

    # --- messages ------------------------------------------------------------------------
    def _init_messages(self) -> None:
        self._msg_joints = JointState()
        self._msg_joints.name = list(self._arm.joint_names)
        self._msg_wrench = WrenchStamped()
        self._msg_wrench.header.frame_id = self._world_frame
        self._msg_contact = ContactState()
        self._msg_contact.header.frame_id = self._world_frame
        self._msg_clock = Clock()

    def _publish(self) -> None:
        """Publish the current state on every output topic, stamped with the sim time."""
        s = self._stepper
        stamp = write_stamp(self.stamp_ns, Time())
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
        contact.contact_onset_time = onset  # NaN: none in this step (REP 117)
        contact.separation_time = separation
        contact.diverged = s.diverged
        contact.status = s.status
        contact.dropped_commands = self.dropped_commands
        contact.timeout_steps = self.timeout_steps
        contact.late_steps = self.late_steps
        lockstep = self._lockstep
        contact.stalls = lockstep.stalls
        contact.paused = self._mode == "lockstep" and lockstep.paused(s.steps)
        self._msg_clock.clock = stamp
        # The wrench goes first and the joint state right after it: a controller answering the
        # state has already been sent the wrench of the same instant, so its contact gate sees
        # this step's force, not the previous one (this ordering is what makes lockstep runs
        # repeat exactly). The contact report and the clock follow the state: in lockstep the
        # controller computes its answer while they are sent, not after.
        self._pub_wrench.publish(wrench)
        self._pub_joints.publish(joints)
        self._pub_contact.publish(contact)
        if self._pub_clock is not None:
            self._pub_clock.publish(self._msg_clock)
        self.steps_published += 1

    # --- stepping ------------------------------------------------------------------------
    def _advance(self, tau: np.ndarray) -> None:
        """One step with torque τ [N m], then publish."""
        try:
            self._stepper.step(tau)
        except DivergenceError as exc:
            self.get_logger().error(str(exc))
        self._publish()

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
            if stamp_ns == self.stamp_ns:  # older: an answer to a state already stepped from
                self._lockstep.offer(tau)
                self._lockstep_step()
            return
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
                wall = moved_wall(wall, request.wall_point, request.wall_normal)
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
            pause = self._reset_pause(request.run_duration, s.steps + 1)  # + the reset's step
        except (ValueError, InvalidMessage) as exc:
            response.success = False
            response.message = f"reset refused, nothing changed: {exc}"
            self.get_logger().warning(response.message)
            return response
        s.wall = wall
        s.reset(q, dq)  # the reset state gets a stamp of its own: one step, not integrated
        self.viewer.clear_path()
        self._command = self._zero
        self._command_stamp_ns = -1
        if self._mode == "realtime":
            self._schedule.use_slot()
        else:
            self._lockstep.run_until(pause, s.steps, time.monotonic())
        self._publish()
        self._lockstep.new_state(s.steps, time.monotonic())
        response.success = True
        write_stamp(self.stamp_ns, response.header.stamp)
        response.header.frame_id = self._world_frame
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
