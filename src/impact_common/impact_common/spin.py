"""The node main loop shared by the suite's executables (Jazzy shutdown pattern)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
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
    rclpy.init(args=list(args) if args is not None else sys.argv)
    node: Node | None = None
    executor = None
    try:
        node = make_node()
        executor = (executor_factory or executor_for(node))()
        node.get_logger().info(f"served by {type(executor).__name__}")
        executor.add_node(node)
        executor.spin()
    except ParameterConfigError as exc:
        print(f"[ERROR] {exc}", file=sys.stderr, flush=True)
        return EXIT_BAD_PARAMETERS
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
