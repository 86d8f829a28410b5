"""Helpers for launch-free tests: a DDS domain of a child job's own (and, re-exported from
:mod:`impact_common.background`, a background spinner and a condition poll)."""

from __future__ import annotations

from .background import Spinner, wait_for

__all__ = ["Spinner", "domain_env", "wait_for"]


def domain_env(offset: int) -> dict[str, str]:
    """``os.environ`` with ``ROS_DOMAIN_ID`` moved by ``offset`` (1..99) from the current one.

    For a child job that must discover only its own nodes: no node left from another test of
    the session (same domain) can answer its service calls or publish on its topics.
    """
    import os

    if not 1 <= offset <= 99:
        raise ValueError(f"offset must be in 1..99, got {offset}")
    base = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    return {**os.environ, "ROS_DOMAIN_ID": str((base + offset) % 100 + (base + offset >= 100))}
