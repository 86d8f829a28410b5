"""The main job's smoke mode starts the three nodes (the simulator and the controller in one
process, or each in its own), sees them, stops every process."""

from __future__ import annotations

import os
import re
import subprocess

import pytest

from impact_common.testing import domain_env


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie has exited; /proc tells.
    with open(f"/proc/{pid}/stat") as handle:
        return handle.read().split()[2] != "Z"


@pytest.mark.parametrize(("layout", "processes"), [("paired", 2), ("separate", 3)])
def test_graph_only_starts_sees_and_stops_all_nodes(tmp_path, layout, processes, job_command):
    out = subprocess.run(
        job_command(tmp_path, "--graph-only", "--processes", layout),
        capture_output=True,
        text=True,
        timeout=120,
        env=domain_env(14),
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "discovered nodes: /impact_controller, /impact_planner, /impact_sim" in out.stdout
    pids = [int(p) for p in re.findall(r"pid (\d+)", out.stdout)]
    assert len(pids) == processes
    if layout == "paired":
        assert "impact_sim+impact_controller (impact_bringup/impact_container): pid" in out.stdout
    assert not any(_alive(pid) for pid in pids if os.path.exists(f"/proc/{pid}"))


def test_bad_option_is_refused_with_a_message(tmp_path, job_command):
    out = subprocess.run(
        job_command(tmp_path, "--experiments", "fig9"),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and "unknown experiment" in out.stderr
    assert not any(tmp_path.iterdir())  # nothing written for a refused command line
