"""What runs in a child process of the system benchmark: bare node, echo nodes, observer.

``bench_system.py`` starts itself as these children (``--bare``, ``--echo waitset|single|events``,
``--observe``; its ``main()`` dispatches here) so that each is a process of its own whose CPU time
[s] and resident memory [kB] are read from ``/proc``. Each serves until Ctrl-C (SIGINT) or
shutdown, then destroys its node and exits 0.

- bare node: an rclpy node that only spins (the resident-memory floor);
- echo node: answers ``/joint_states`` on ``/joint_commands`` with the controller's QoS, served by
  a raw rcl wait set built once (the floor of the 1 kHz loop), rclpy's SingleThreadedExecutor or
  EventsExecutor (the executor choice);
- observer: subscribed to the loop's five topics for a whole run, as a recorder or a bridge.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rclpy.executors import Executor
    from rclpy.node import Node

#: Joints of the arm in the JointState messages the echo answers and the driver sends.
N_JOINTS = 3

#: What a recorder or a bridge subscribes to: the loop's five topics.
OBSERVED_TOPICS = (
    ("/joint_states", "sensor_msgs.msg", "JointState"),
    ("/joint_commands", "sensor_msgs.msg", "JointState"),
    ("/wall/wrench", "geometry_msgs.msg", "WrenchStamped"),
    ("/impact_sim/contact", "impact_interfaces.msg", "ContactState"),
    ("/impact_controller/state", "impact_interfaces.msg", "ImpactControllerState"),
)


def _serve(node: Node, spin: Callable[[], object]) -> int:
    """A child process's main loop: ``spin()`` until Ctrl-C or shutdown, then destroy ``node``
    and shut rclpy down. Returns the exit status (0)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    try:
        spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _serve_with(node: Node, executor: Executor) -> int:
    """:func:`_serve` with ``node`` alone in ``executor``."""
    executor.add_node(node)
    return _serve(node, executor.spin)


def bare_main() -> int:
    """A bare rclpy node that only spins (the RSS floor)."""
    import rclpy
    from rclpy.node import Node

    rclpy.init()
    node = Node("bench_bare")
    return _serve(node, lambda: rclpy.spin(node))


def _waitset_echo(
    node: Node, on_state: Callable[[object], None], sub: object = None, side: object = None
) -> None:
    """Serve ``node``'s subscription ``sub`` (default: its only one) from a raw rcl wait set
    built once (the floor); ``side``, another subscription, is only held for ``on_state`` to
    take from (the controller's wrench).

    What any Python loop over rclpy must at least do per message: re-add the subscription and
    the SIGINT guard condition to the kept wait set, wait, take, call. (Private rclpy API, as
    in impact_common.hot_loop; this is the floor it is measured against.)
    """
    import contextlib

    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.signals import SignalHandlerGuardCondition

    if sub is None:
        (sub,) = node.subscriptions
    context = node.context
    sigint = SignalHandlerGuardCondition(context)
    side_handle = side.handle if side is not None else contextlib.nullcontext()
    with sub.handle, side_handle, sigint.handle, context.handle:
        ws = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, context.handle)
        handle, msg_type = sub.handle, sub.msg_type
        while context.ok():
            ws.clear_entities()
            ws.add_subscription(handle)
            ws.add_guard_condition(sigint.handle)
            ws.wait(-1)
            taken = handle.take_message(msg_type, False)
            if taken is not None:
                on_state(taken[0])
    del rclpy


def echo_main(executor_name: str) -> int:
    """A bare rclpy echo node: answers /joint_states on /joint_commands with the same QoS.

    ``executor_name``: ``waitset`` (a raw wait set built once), ``single`` (rclpy's
    SingleThreadedExecutor) or ``events`` (rclpy.experimental.EventsExecutor).
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from impact_control.controller_node import INPUT_QOS, OUTPUT_QOS

    rclpy.init()
    node = Node("bench_echo")
    pub = node.create_publisher(JointState, "/joint_commands", OUTPUT_QOS)
    reply = JointState()
    reply.name = ["joint1", "joint2", "joint3"]
    reply.effort = [0.0] * N_JOINTS

    def on_state(msg: JointState) -> None:
        reply.header.stamp = msg.header.stamp
        pub.publish(reply)

    node.create_subscription(JointState, "/joint_states", on_state, INPUT_QOS)
    if executor_name == "waitset":
        return _serve(node, lambda: _waitset_echo(node, on_state))
    return _serve_with(
        node, EventsExecutor() if executor_name == "events" else SingleThreadedExecutor()
    )


def observer_main() -> int:
    """A raw rclpy observer: subscribed to the five loop topics, SingleThreadedExecutor."""
    import importlib

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = Node("bench_observer")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    for topic, module, name in OBSERVED_TOPICS:
        msg_type = getattr(importlib.import_module(module), name)

        node.create_subscription(msg_type, topic, lambda _msg: None, qos)
    return _serve_with(node, SingleThreadedExecutor())
