"""The main job's own ROS graph: a DDS domain no other job (or robot) on this machine uses.

Two jobs on one domain answer each other's service calls and mix their topics; a job on a real
robot's domain would publish torques on its ``/joint_commands``. So, unless the user names a
domain (``ROS_DOMAIN_ID`` set), the job takes a free one from :data:`PRIVATE_DOMAINS`:

- held: a lock file per domain (``flock``, released when the job's process ends, even killed),
  so two jobs started together never take the same one;
- unused: no DDS participant of Fast DDS's port scheme has bound the first participant's
  unicast port of that domain on this host (7400 + 250 d + 10, the RTPS spec's default).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import socket
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO

#: Domains the job may take: above the small numbers people configure by hand, up to 101, the
#: largest whose ports stay below Linux's ephemeral range (ROS 2's "domain ID" guidance).
PRIVATE_DOMAINS = range(30, 102)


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
    """A domain for the job; ``chosen`` is False when the user's ROS_DOMAIN_ID was taken."""

    domain: int
    chosen: bool
    _lock: IO[bytes] | None = None

    def release(self) -> None:
        """Let another job take the domain."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None


def lease_domain(env: dict[str, str] | None = None, lock_dir: Path | None = None) -> DomainLease:
    """The user's ``ROS_DOMAIN_ID`` if set, else a free private domain, held until released.

    Raises:
        RuntimeError: every private domain is taken.
    """
    env = os.environ if env is None else env
    if env.get("ROS_DOMAIN_ID", "").strip():
        return DomainLease(int(env["ROS_DOMAIN_ID"]), chosen=False)
    folder = lock_dir or Path(tempfile.gettempdir()) / "impact_suite_domains"
    folder.mkdir(parents=True, exist_ok=True)
    domains = list(PRIVATE_DOMAINS)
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
    raise RuntimeError(f"no free ROS domain in {PRIVATE_DOMAINS.start}..{PRIVATE_DOMAINS.stop - 1}")
