"""The lean loop: the floor of the suite's 1 kHz loop between two processes (issue 25).

Two child processes that move exactly the suite's messages, on the suite's topics with its QoS,
and do the simulator's physics, with nothing else: no parameters, no guard, no counters beyond
those the measurement reads, no services, no viewer timers, no checks of the commands.

- lean simulator (``--lean-sim lockstep|realtime``): the suite's own :class:`Stepper` (the paper
  arm, the default wall) takes each step; then the wrench, the joint state, the contact report
  and the clock go out (the simulator node's order). ``lockstep``: a step per command, served by
  a raw wait set built once; ``realtime``: a step every 1 ms of the wall clock (sleeping to the
  deadline), the newest command taken without waiting.
- lean controller (``--lean-ctrl``): a raw wait set on ``/joint_states``; each state is answered
  with a zero-torque ``/joint_commands`` and an ``ImpactControllerState`` (two back), the
  wrench taken beside it as the controller node does.

:func:`system_measure.node_loop` measures them with the nodes' own rig (``lean=True``): the same
counters (the contact report's stamp, late and timeout steps; the controller state's
``commands_sent``) and the same ``/proc`` CPU. What the suite's nodes cost above this pair is
their own overhead; what this pair costs is Fast DDS, rclpy's messages and the physics.
"""

from __future__ import annotations

import time
from array import array

STEP_NS = 1_000_000
#: Lockstep: the state is sent again when no command came for this long [ns] (as the
#: simulator node does after its lockstep_timeout: a state sent before the match is lost).
RESEND_NS = 100_000_000


def _kept_wait_set(node: object, handles: list) -> tuple:
    """A raw rcl wait set for ``handles`` and the SIGINT guard (private rclpy API, as in
    ``impact_common.hot_loop`` and the echo floor)."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.signals import SignalHandlerGuardCondition

    sigint = SignalHandlerGuardCondition(node.context)
    ws = _rclpy.WaitSet(len(handles), 1, 0, 0, 0, 0, node.context.handle)
    return ws, sigint


def lean_sim_main(mode: str) -> int:
    """The lean simulator (see the module docstring); serves until Ctrl-C."""
    import numpy as np
    import rclpy
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import WrenchStamped
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from system_children import _serve

    from impact_dynamics.model.robots import load_robot
    from impact_interfaces.msg import ContactState
    from impact_sim.contact import Wall
    from impact_sim.reset import validate_reset
    from impact_sim.simulator_params import OUTPUT_QOS, command_qos
    from impact_sim.stepper import Stepper

    rclpy.init()
    node = Node("lean_sim")
    arm = load_robot("paper_3r").arm
    wall = Wall((2.0, 0.0), (-1.0, 0.0))
    stepper = Stepper(arm, wall)
    q, dq = validate_reset(arm, wall, np.radians([60.0, -60.0, -60.0]), None, 0.1)
    stepper.set_state(q, dq)
    pubs = {
        "wrench": node.create_publisher(WrenchStamped, "/wall/wrench", OUTPUT_QOS),
        "joints": node.create_publisher(JointState, "/joint_states", OUTPUT_QOS),
        "contact": node.create_publisher(ContactState, "/impact_sim/contact", OUTPUT_QOS),
        "clock": node.create_publisher(Clock, "/clock", OUTPUT_QOS),
    }
    joints, wrench, contact, clock = JointState(), WrenchStamped(), ContactState(), Clock()
    joints.name = list(arm.joint_names)
    late = [0]

    def publish() -> None:
        stamp = Time()
        stamp.sec, stamp.nanosec = divmod(stepper.steps * STEP_NS, 1_000_000_000)
        r = stepper.reading()
        joints.header.stamp = wrench.header.stamp = contact.header.stamp = stamp
        joints.position = array("d", stepper.q.tolist())
        joints.velocity = array("d", stepper.dq.tolist())
        joints.effort = array("d", stepper.tau.tolist())
        wrench.wrench.force.x, wrench.wrench.force.y = r.force
        contact.in_contact, contact.penetration = r.in_contact, r.penetration
        contact.tip.x, contact.tip.y = r.tip
        contact.late_steps = late[0]
        clock.clock = stamp
        pubs["wrench"].publish(wrench)
        pubs["joints"].publish(joints)
        pubs["contact"].publish(contact)
        pubs["clock"].publish(clock)

    sub = node.create_subscription(
        JointState, "/joint_commands", lambda _m: None, command_qos("best_effort")
    )
    ws, sigint = _kept_wait_set(node, [sub.handle])
    zero = np.zeros(arm.n)

    def serve() -> None:
        handle, context = sub.handle, node.context
        with handle, sigint.handle, context.handle:
            publish()
            deadline = time.monotonic_ns()
            tau = zero
            while context.ok():
                if mode == "realtime":
                    deadline += STEP_NS
                    wait = deadline - time.monotonic_ns()
                    if wait > 0:
                        time.sleep(wait * 1e-9)
                    elif wait < -STEP_NS:
                        late[0] += 1
                    taken = handle.take_message(JointState, False)
                    if taken is not None:
                        tau = np.asarray(taken[0].effort, dtype=float)
                else:
                    ws.clear_entities()
                    ws.add_subscription(handle)
                    ws.add_guard_condition(sigint.handle)
                    ws.wait(RESEND_NS)
                    taken = handle.take_message(JointState, False)
                    if taken is None:  # sent before the controller matched: sent again
                        publish()
                        continue
                    tau = np.asarray(taken[0].effort, dtype=float)
                stepper.step(tau)
                publish()

    return _serve(node, serve)


def lean_ctrl_main() -> int:
    """The lean controller (see the module docstring); serves until Ctrl-C."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from system_children import N_JOINTS, _serve, _waitset_echo

    from impact_control.controller_node import INPUT_QOS, OUTPUT_QOS
    from impact_interfaces.msg import ImpactControllerState

    rclpy.init()
    node = Node("lean_ctrl")
    command_pub = node.create_publisher(JointState, "/joint_commands", OUTPUT_QOS)
    state_pub = node.create_publisher(ImpactControllerState, "/impact_controller/state", OUTPUT_QOS)
    wrench_sub = node.create_subscription(WrenchStamped, "/wall/wrench", lambda _m: None, INPUT_QOS)
    sub = node.create_subscription(JointState, "/joint_states", lambda _m: None, INPUT_QOS)
    command, state = JointState(), ImpactControllerState()
    command.name = ["joint1", "joint2", "joint3"]
    zero = array("d", [0.0] * N_JOINTS)

    def on_state(msg: JointState) -> None:
        wrench_sub.handle.take_message(WrenchStamped, False)  # taken beside it, as the node does
        command.header.stamp = state.header.stamp = msg.header.stamp
        command.effort = zero
        command_pub.publish(command)
        state.commands_sent += 1
        state_pub.publish(state)

    return _serve(node, lambda: _waitset_echo(node, on_state, sub, wrench_sub))
