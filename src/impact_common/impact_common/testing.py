"""Helpers for launch-free tests: a DDS domain of a child job's own, a node that records what it
hears, a JointState builder (and, re-exported from :mod:`impact_common.background`, a background
spinner and a condition poll)."""

from __future__ import annotations

import threading
from collections.abc import Iterable

from rclpy.node import Node
from sensor_msgs.msg import JointState

from .background import Spinner, wait_for

__all__ = ["RecordingNode", "Spinner", "domain_env", "joint_state", "wait_for"]


def domain_env(offset: int) -> dict[str, str]:
    """``os.environ`` with ``ROS_DOMAIN_ID`` moved by ``offset`` (1..99) from the current one,
    wrapping within the session's band of domains (``IMPACT_DOMAIN_BAND`` = ``start:size``,
    default 1..100; the test conftest gives each pytest-xdist worker a band of its own).

    For a child job that must discover only its own nodes: no node left from another test of
    the session (same domain) can answer its service calls or publish on its topics.
    """
    import os

    start, size = (int(v) for v in os.environ.get("IMPACT_DOMAIN_BAND", "1:100").split(":"))
    if not 1 <= offset < min(size, 100):
        raise ValueError(f"offset must be in 1..{min(size, 100) - 1}, got {offset}")
    base = int(os.environ.get("ROS_DOMAIN_ID", str(start)))
    return {**os.environ, "ROS_DOMAIN_ID": str(start + (base - start + offset) % size)}


def joint_state(
    stamp_ns: int,
    names: Iterable[str],
    position: Iterable[float] = (),
    velocity: Iterable[float] = (),
    effort: Iterable[float] = (),
) -> JointState:
    """A JointState stamped ``stamp_ns`` [ns] with the given names and fields (as floats)."""
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg


class RecordingNode(Node):
    """A test node that keeps every message of the topics it :meth:`record` s, under one lock.

    The lists fill from the executor's thread; read them (or copy them) under :attr:`lock`.
    """

    def __init__(self, node_name: str, **kwargs: object) -> None:
        super().__init__(node_name, **kwargs)
        self.lock = threading.Lock()
        self._recorded: list[list] = []

    def record(self, msg_type: type, topic: str, qos: object) -> list:
        """Subscribe to ``topic``; return the list each message is appended to, in order."""
        received: list = []

        def keep(msg: object) -> None:
            with self.lock:
                received.append(msg)

        self.create_subscription(msg_type, topic, keep, qos)
        self._recorded.append(received)
        return received

    def clear(self) -> None:
        """Forget every message recorded so far (the lists stay the same objects)."""
        with self.lock:
            for received in self._recorded:
                received.clear()
