"""The system benchmark's processes: its DDS domain, starting itself as a child, stopping
children, and what ``/proc`` says of them (CPU time [s], resident memory [kB]).

A child is ``python bench/bench_system.py <args>`` in a session of its own; ``bench_system.main``
hands ``--bare``, ``--echo <kind>`` and ``--observe`` to :mod:`system_children`.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

#: The script a child process runs (its ``main()`` dispatches to system_children).
BENCH_SYSTEM = Path(__file__).with_name("bench_system.py")


#: The domain lease of this process (held while it runs: its children inherit the domain).
_LEASES: list = []


def isolate() -> None:
    """A private DDS domain on localhost for this benchmark's nodes and children: the user's
    ``ROS_DOMAIN_ID`` when set, else a free one (:func:`impact_common.domains.
    lease_free_domain`: no other graph of the machine uses it), held while this process runs."""
    if "ROS_DOMAIN_ID" not in os.environ:
        from impact_common.domains import lease_free_domain

        _LEASES.append(lease_free_domain())
        os.environ["ROS_DOMAIN_ID"] = str(_LEASES[-1].domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def remap(prefix: str) -> list[str]:
    """ROS arguments that move the echo's two topics under ``prefix``."""
    return [
        "--ros-args",
        "-r",
        f"/joint_states:={prefix}/joint_states",
        "-r",
        f"/joint_commands:={prefix}/joint_commands",
    ]


def self_process(*args: str) -> subprocess.Popen:
    """Start ``bench_system.py <args>`` as a child process in a session of its own."""
    return subprocess.Popen([sys.executable, str(BENCH_SYSTEM), *args], start_new_session=True)


def stop(popen: subprocess.Popen) -> None:
    """Stop a child: SIGINT, then SIGTERM, then SIGKILL, each given 5 s to end it."""
    for sig in (2, 15, 9):
        if popen.poll() is not None:
            return
        popen.send_signal(sig)
        try:
            popen.wait(5)
        except subprocess.TimeoutExpired:
            continue


def cpu_s(pid: int) -> float:
    """CPU time [s] (user + system) used so far by process ``pid``."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_kb(pid: int) -> int:
    """Resident memory (VmRSS) [kB] of process ``pid``; 0 if ``/proc`` does not say."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def wait_until(predicate: Callable[[], bool], timeout: float) -> bool:
    """Poll ``predicate`` every 20 ms for up to ``timeout`` [s]; its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return bool(predicate())
