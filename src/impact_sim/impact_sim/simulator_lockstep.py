"""The simulator node's lockstep mode: a step per command, the stall timer, the run service.

A mixin of :class:`impact_sim.simulator_node.SimulatorNode` (its state and publishers are the
node's); the bookkeeping of which command steps the simulation and when it pauses is
:class:`impact_sim.lockstep.LockstepRun`. State k is published, the first command stamped with
state k takes the step k → k+1 — never anything else; a wait longer than ``lockstep_timeout``
(wall clock) is reported as a stall and the state is sent again. ``/impact_sim/run``
(RunSimulation) runs a number of steps, a sim duration, or up to a sim time; a reset's
``run_duration`` is checked here too (:meth:`LockstepMode._reset_pause`).
"""

from __future__ import annotations

import math
import time

from builtin_interfaces.msg import Time

from impact_interfaces.srv import RunSimulation

from .lockstep import steps_for


def write_stamp(total_ns: int, msg: Time) -> Time:
    """Write the sim time ``total_ns`` [ns] into the builtin_interfaces Time ``msg``; returns it."""
    msg.sec, msg.nanosec = divmod(total_ns, 1_000_000_000)
    return msg


class LockstepMode:
    """The lockstep callbacks (mixed into the simulator node)."""

    def _on_lockstep_timer(self) -> None:
        waited = self._lockstep.stalled(time.monotonic())
        if waited is not None:
            # ask again: a command lost on the way (best effort) is answered anew; a second
            # answer to the same state changes nothing (the first one counts)
            self._pub_joints.publish(self._msg_joints)
            self.get_logger().warning(
                f"lockstep stalled at t = {self.stamp_ns * 1e-9:.6f} s: no command stamped with "
                f"this state for {waited:.2f} s (stall {self._lockstep.stalls}); the state was "
                "sent again and the simulator waits, nothing is stepped without the command "
                "(is the controller running, and does its QoS match command_reliability?)"
            )

    def _lockstep_step(self) -> None:
        """Take the step the kept command answers, if there is one and the run goes on."""
        run = self._lockstep
        tau = run.take(self._stepper.steps)
        if tau is None:
            return
        waited = run.waiting(time.monotonic())
        self._advance(tau)
        run.new_state(self._stepper.steps, time.monotonic())
        if waited > run.stall_timeout:
            self.get_logger().warning(f"lockstep resumed after waiting {waited:.2f} s")

    # --- runs ----------------------------------------------------------------------------
    def _reset_pause(self, run_duration: float, step: int) -> int:
        """The step a lockstep run from the reset state ``step`` pauses at: ``run_duration``
        [s] of sim time (0 or −0.0: ``reset_run_duration``; < 0: stay paused); ``step`` in
        realtime mode, which ignores it.

        Raises:
            ValueError: a non-finite run_duration, or one past the latest stamp.
        """
        if self._mode != "lockstep":
            return step
        if not math.isfinite(run_duration):
            raise ValueError(
                f"run_duration must be finite [s] (0: reset_run_duration, < 0: stay paused), "
                f"got {run_duration!r}"
            )
        run = run_duration if run_duration else self._reset_run_duration
        try:
            return steps_for(self._period_ns, step, duration=max(run, 0.0))
        except ValueError as exc:
            raise ValueError(f"run_duration: {exc}") from exc

    def _on_run(
        self, request: RunSimulation.Request, response: RunSimulation.Response
    ) -> RunSimulation.Response:
        steps = self._stepper.steps
        write_stamp(self.stamp_ns, response.header.stamp)
        response.header.frame_id = self._world_frame
        try:
            if self._mode != "lockstep":
                raise ValueError("the simulator runs in realtime mode (the wall clock runs it)")
            pause = steps_for(
                self._period_ns,
                steps,
                steps=request.steps,
                duration=request.duration,
                until=request.until,
            )
        except ValueError as exc:
            response.success = False
            response.message = f"run refused, nothing changed: {exc}"
            self.get_logger().warning(response.message)
            return response
        self._lockstep.run_until(pause, steps, time.monotonic())
        write_stamp(pause * self._period_ns, response.pause_at)
        response.success = True
        now, end = self.stamp_ns * 1e-9, pause * self._period_ns * 1e-9
        response.message = (
            f"running from t = {now:.6f} s to {end:.6f} s"
            if pause > steps
            else f"paused at t = {now:.6f} s"
        )
        self._lockstep_step()  # the current state's command may be here already
        return response
