"""The node main loop shared by the suite's executables (Jazzy shutdown pattern)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from .hot_loop import executor_for
from .params import ParameterConfigError

#: Exit status for invalid start parameters.
EXIT_BAD_PARAMETERS = 2


def run_node(
    make_node: Callable[[], Node],
    args: Sequence[str] | None = None,
    *,
    executor_factory: Callable[[], object] | None = None,
) -> int:
    """Init rclpy, build the node, spin until Ctrl-C or shutdown, clean up; return an exit code.

    The executor is ``executor_factory()`` when given, else the one the node's ``executor``
    parameter selects (:func:`impact_common.hot_loop.executor_for`: the
    :class:`~impact_common.hot_loop.HotLoop` unless ``executor:=single_threaded``).
    Invalid start parameters (:class:`ParameterConfigError`) print their message and return
    :data:`EXIT_BAD_PARAMETERS`.
    """
    return run_nodes([make_node], args, executor_factory=executor_factory)


def run_nodes(
    make_nodes: Sequence[Callable[[], Node]],
    args: Sequence[str] | None = None,
    *,
    executor_factory: Callable[[], object] | None = None,
) -> int:
    """:func:`run_node` for several nodes in one process, served by one executor (the one the
    first node's ``executor`` parameter selects, unless ``executor_factory`` is given): the
    nodes are built in order, and a node that refuses its parameters ends the process with
    :data:`EXIT_BAD_PARAMETERS` after the ones built before it are destroyed."""
    rclpy.init(args=list(args) if args is not None else sys.argv)
    nodes: list[Node] = []
    executor = None
    try:
        for make_node in make_nodes:
            nodes.append(make_node())
        executor = (executor_factory or executor_for(nodes[0]))()
        for node in nodes:
            node.get_logger().info(f"served by {type(executor).__name__}")
            executor.add_node(node)
        executor.spin()
    except ParameterConfigError as exc:
        print(f"[ERROR] {exc}", file=sys.stderr, flush=True)
        return EXIT_BAD_PARAMETERS
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if rclpy.ok():
            raise
        # Ctrl-C shut the context down while rclpy's executor was building its wait set: rclpy
        # raises RCLError ("the given context is not valid") there instead of
        # ExternalShutdownException; a clean stop all the same (seen under load, exit 1 before)
    finally:
        if executor is not None:
            executor.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
