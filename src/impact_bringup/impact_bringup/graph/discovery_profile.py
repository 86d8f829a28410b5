"""The Fast DDS profile of the suite's own graphs: participants announce themselves every 0.25 s.

Fast DDS announces a participant a few times at start-up, then every 3 s. When the main job
starts its node processes, the job's participant often misses a node's first announcements and
sees it only at its next periodic one: in 4 starts of the suite from a script, the job's client
saw the planner 4.0–4.7 s after the start (and once every node only at 4.7 s). With
``config/fastdds_discovery.xml`` (announcements every 0.25 s, nothing else changed) it saw
every node 1.2–1.9 s after the start in 4 starts, and the main job printed "nodes up" 1.3–1.5 s
after its run folder instead of about 3.8 s.

:func:`with_discovery_profile` points Fast DDS at that file in an environment, unless the
user points it at a profile of their own. The job applies it to its own process before
``rclpy.init`` and to its nodes (:func:`impact_bringup.graph.suite.default_env`); the test suite to
its session (the root ``conftest.py``).
"""

from __future__ import annotations

from collections.abc import MutableMapping
from pathlib import Path

from ament_index_python.packages import get_package_share_directory

#: The variables that name a Fast DDS XML profile: Fast DDS 2 (ROS 2 Jazzy's) reads the first,
#: Fast DDS 3 the second; each ignores the other's.
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def discovery_profile_path() -> Path:
    """The installed ``fastdds_discovery.xml`` (share/impact_bringup/config)."""
    return Path(get_package_share_directory("impact_bringup"), "config", "fastdds_discovery.xml")


def with_discovery_profile(env: MutableMapping[str, str]) -> MutableMapping[str, str]:
    """``env`` with both :data:`PROFILE_VARIABLES` naming :func:`discovery_profile_path`, unless
    either is set already (a profile of the user's own is kept); changed in place, returned."""
    if not any(env.get(name) for name in PROFILE_VARIABLES):
        path = str(discovery_profile_path())
        for name in PROFILE_VARIABLES:
            env[name] = path
    return env
