"""The node main loop shared by the suite's executables (Jazzy shutdown pattern)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from .params import ParameterConfigError

#: Exit status for invalid start parameters.
EXIT_BAD_PARAMETERS = 2


def run_node(
    make_node: Callable[[], Node],
    args: Sequence[str] | None = None,
    *,
    executor_factory: Callable[[], object] = SingleThreadedExecutor,
) -> int:
    """Init rclpy, build the node, spin until Ctrl-C or shutdown, clean up; return an exit code.

    Invalid start parameters (:class:`ParameterConfigError`) print their message and return
    :data:`EXIT_BAD_PARAMETERS`.
    """
    rclpy.init(args=list(args) if args is not None else sys.argv)
    node: Node | None = None
    try:
        node = make_node()
        executor = executor_factory()
        executor.add_node(node)
        executor.spin()
    except ParameterConfigError as exc:
        print(f"[ERROR] {exc}", file=sys.stderr, flush=True)
        return EXIT_BAD_PARAMETERS
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
