"""impact_common.domains: a free DDS domain is one no lock holds and no participant uses."""

from __future__ import annotations

import os
import socket

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node

from impact_common.domains import (
    TEST_DOMAINS,
    lease_domain,
    lease_free_domain,
    participant_port,
)
from impact_common.testing import domain_env


def test_the_port_is_the_rtps_default_of_participant_0() -> None:
    assert participant_port(0) == 7410  # PB 7400 + d3 10
    assert participant_port(25) == 7400 + 250 * 25 + 10


def test_a_bound_port_and_a_held_lock_are_skipped(tmp_path) -> None:
    free = lease_free_domain(TEST_DOMAINS, tmp_path)  # a domain nobody uses: ours to test with
    other = lease_free_domain(TEST_DOMAINS, tmp_path)
    pair = [free.domain, other.domain]
    free.release()
    other.release()
    # a socket on the first one's port: what a participant of that domain binds
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("", participant_port(pair[0])))
        for _ in range(10):  # whichever it tries first
            lease = lease_free_domain(pair, tmp_path)
            assert lease.domain == pair[1] and lease.chosen
            lease.release()
        held = lease_free_domain(pair, tmp_path)
        with pytest.raises(RuntimeError, match="no free ROS domain"):
            lease_free_domain(pair, tmp_path)  # the second one is held now
        held.release()
    lease = lease_free_domain(pair[:1], tmp_path)  # the port is free again
    assert lease.domain == pair[0]
    lease.release()


def test_a_domain_with_a_dds_participant_is_in_use(tmp_path) -> None:
    """A real participant (an rclpy context with a node) makes its domain busy."""
    lease = lease_free_domain(TEST_DOMAINS, tmp_path)
    domain = lease.domain
    lease.release()
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node("domain_user", context=context)
    try:
        with pytest.raises(RuntimeError, match="no free ROS domain"):
            lease_free_domain([domain], tmp_path)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    lease_free_domain([domain], tmp_path).release()  # free once it has gone


def test_the_job_takes_the_users_domain_when_set(tmp_path) -> None:
    lease = lease_domain({"ROS_DOMAIN_ID": "42"}, tmp_path)
    assert lease.domain == 42 and not lease.chosen
    lease = lease_domain({}, tmp_path)
    assert 30 <= lease.domain <= 101 and lease.chosen
    lease.release()


def test_a_child_job_gets_a_free_domain_of_its_own() -> None:
    session = int(os.environ["ROS_DOMAIN_ID"])
    a, b = int(domain_env(91)["ROS_DOMAIN_ID"]), int(domain_env(92)["ROS_DOMAIN_ID"])
    assert len({session, a, b}) == 3
    assert int(domain_env(91)["ROS_DOMAIN_ID"]) == a  # the same offset: the same domain
    with pytest.raises(ValueError):
        domain_env(0)
