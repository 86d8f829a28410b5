"""The executors a rig (and a user's test) spins its nodes with, by name."""

from __future__ import annotations

import warnings

from rclpy.context import Context
from rclpy.executors import Executor, MultiThreadedExecutor, SingleThreadedExecutor

from impact_common.hot_loop import HotLoop

#: Executors by name: ``single_threaded``, ``hot_loop`` (the suite's own), ``multi_threaded``
#: (rclpy's, its default threads) or ``multi_threaded:N`` (N threads).
EXECUTOR_NAMES = ("single_threaded", "hot_loop", "multi_threaded")


def make_executor(name: str, context: Context) -> Executor:
    """The executor ``name`` names (see :data:`EXECUTOR_NAMES`).

    Raises:
        ValueError: an unknown name.
    """
    kind, _, threads = name.partition(":")
    if kind == "single_threaded" and not threads:
        return SingleThreadedExecutor(context=context)
    if kind == "hot_loop" and not threads:
        return HotLoop(context=context)
    if kind == "multi_threaded":
        with warnings.catch_warnings():  # one thread is a case to test, not a mistake here
            warnings.simplefilter("ignore", UserWarning)
            return MultiThreadedExecutor(
                num_threads=int(threads) if threads else None, context=context
            )
    raise ValueError(
        f"executor must be one of {EXECUTOR_NAMES} (or multi_threaded:N), got {name!r}"
    )
