"""Helpers for launch-free tests: a free DDS domain of a child job's own, a node that records
what it hears, a JointState builder (and, re-exported from :mod:`impact_common.background`, a
background spinner and a condition poll)."""

from __future__ import annotations

import atexit
import threading
from collections.abc import Iterable

from rclpy.node import Node
from sensor_msgs.msg import JointState

from .background import Spinner, wait_for
from .domains import TEST_DOMAINS, DomainLease, lease_free_domain

__all__ = ["RecordingNode", "Spinner", "domain_env", "joint_state", "wait_for"]


#: The domains :func:`domain_env` leased, by offset: held until the process ends.
_CHILD_DOMAINS: dict[int, DomainLease] = {}


def domain_env(offset: int) -> dict[str, str]:
    """``os.environ`` with ``ROS_DOMAIN_ID`` set to a free domain of ``offset``'s own: leased
    (:func:`impact_common.domains.lease_free_domain` of ``TEST_DOMAINS``) at the first call
    with ``offset`` and held until the process ends, so the same offset names the same domain
    for the whole session and two offsets never one domain; never the session's own (the root
    ``conftest.py`` holds it), nor one another graph of the machine uses.

    For a child job that must discover only its own nodes: no node left from another test of
    the session, nor anyone else's, can answer its service calls or publish on its topics.

    Raises:
        ValueError: ``offset`` not >= 1.
        RuntimeError: no free domain left.
    """
    import os

    if not offset >= 1:
        raise ValueError(f"offset must be >= 1, got {offset}")
    lease = _CHILD_DOMAINS.get(offset)
    if lease is None:
        lease = _CHILD_DOMAINS[offset] = lease_free_domain(TEST_DOMAINS)
        atexit.register(lease.release)
    return {**os.environ, "ROS_DOMAIN_ID": str(lease.domain)}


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
