"""A ROS graph of its own: a DDS domain no other job, test or robot on this machine uses.

Two graphs on one domain answer each other's service calls and mix their topics (with 12 idle
lockstep simulators on other domains of the machine, tests that landed on one of theirs got a
reset answered by the foreign simulator: 0.3526 mm instead of 0.2763 mm); a job on a real
robot's domain would publish torques on its ``/joint_commands``. So the main job (unless the
user names a domain: ``ROS_DOMAIN_ID`` set), the test sessions and the ``impact_rig`` plugin
all take a domain with :func:`lease_free_domain`:

- held: a lock file per domain (``flock``, released when the lease is, or when the process
  ends, even killed), so two graphs started together never take the same one;
- unused: no DDS participant of Fast DDS's port scheme has bound the first participant's
  unicast port of that domain on this host (7400 + 250 d + 10, the RTPS spec's default) — a
  graph of anyone's, locks or not (another checkout's tests, a ``ros2 run`` by hand).

The lock folder is shared (``$TMPDIR/impact_suite_domains``): the job, the tests and the rigs
of every checkout on the machine skip each other's domains. No ROS import here.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import socket
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

#: Domains the job and a rig may take: above the small numbers people configure by hand, up to
#: 101, the largest whose ports stay below Linux's ephemeral range (ROS 2's "domain ID"
#: guidance).
PRIVATE_DOMAINS = range(30, 102)
#: Domains a test session and its child jobs may take: every one of Fast DDS's port scheme but
#: 0 (ROS's default, a robot's). The tests discover on localhost only, where the port check
#: sees every graph; a session holds a dozen or so at once.
TEST_DOMAINS = range(1, 233)


def participant_port(domain: int) -> int:
    """The RTPS default unicast port of participant 0 of ``domain``: PB + DG·d + d3."""
    return 7400 + 250 * domain + 10


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind(("", port))
        except OSError:
            return False
    return True


@dataclass
class DomainLease:
    """A domain for a graph; ``chosen`` is False when the user's ROS_DOMAIN_ID was taken."""

    domain: int
    chosen: bool
    _lock: IO[bytes] | None = None

    def release(self) -> None:
        """Let another graph take the domain."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None


def lease_free_domain(
    domains: Sequence[int] = PRIVATE_DOMAINS, lock_dir: Path | None = None
) -> DomainLease:
    """A domain of ``domains`` that no lock holds and no participant uses, held until released
    (tried from a random one on, so that graphs started together rarely try the same first).

    Raises:
        RuntimeError: every domain of ``domains`` is taken.
    """
    folder = lock_dir or Path(tempfile.gettempdir()) / "impact_suite_domains"
    folder.mkdir(parents=True, exist_ok=True)
    domains = list(domains)
    start = random.randrange(len(domains))
    for domain in domains[start:] + domains[:start]:
        handle = open(folder / f"{domain}.lock", "wb")  # noqa: SIM115 (held while leased)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        if _port_free(participant_port(domain)):
            return DomainLease(domain, chosen=True, _lock=handle)
        with contextlib.suppress(OSError):
            handle.close()
    raise RuntimeError(f"no free ROS domain in {domains[0]}..{domains[-1]}")


def lease_domain(env: Mapping[str, str] | None = None, lock_dir: Path | None = None) -> DomainLease:
    """The main job's: the user's ``ROS_DOMAIN_ID`` if set (to join a graph on purpose), else
    a free private domain (:func:`lease_free_domain`), held until released.

    Raises:
        RuntimeError: every private domain is taken.
    """
    env = os.environ if env is None else env
    if env.get("ROS_DOMAIN_ID", "").strip():
        return DomainLease(int(env["ROS_DOMAIN_ID"]), chosen=False)
    return lease_free_domain(PRIVATE_DOMAINS, lock_dir)
