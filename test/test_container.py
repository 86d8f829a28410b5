"""``impact_container``: the simulator and the controller in one process (issue 25).

The pair in one process gives the same lockstep impact, to the last digit, as the in-process
single-threaded reference and as one process per node; a bad command line or a node that
refuses its parameters ends the container with exit 2 and the reason; a killed container is
reported as both of its nodes, each naming the other as sharing its process.
"""

from __future__ import annotations

import re
import subprocess

import pytest

from impact_bringup.graph.container import parse_nodes
from impact_bringup.graph.suite import PAIRED, Suite, container_process
from impact_bringup.job.run import dead_nodes_error
from impact_bringup.testing import ImpactRig
from impact_common.processes import executable_path
from impact_common.testing import domain_env

CONTROLLER = {"h1": 5.0, "h2": 1.0}
WALL = {"contact_point": (2.0, 0.0), "wall_normal": (-1.0, 0.0), "h1": 5.0}
DURATION = 0.4


def _peaks(rig: ImpactRig, runs: int) -> list[float]:
    plan = rig.plan(**WALL)
    impacts = [rig.impact(plan.configuration.position, DURATION) for _ in range(runs)]
    for impact in impacts:
        assert len(impact.contacts) == 401 and impact.timeout_steps == 0
    return [impact.peak_penetration for impact in impacts]


@pytest.fixture(scope="module")
def reference() -> float:
    """The in-process single-threaded peak [m] (the reference of test_any_executor too)."""
    rig = ImpactRig("single_threaded", controller=CONTROLLER)
    try:
        (expected,) = _peaks(rig, 1)
    finally:
        rig.close()
    return expected


@pytest.mark.parametrize("executor", ["hot_loop", "single_threaded"])
def test_the_pair_in_one_process_gives_the_same_impact(
    reference: float, executor: str, tmp_path, monkeypatch
) -> None:
    """The container's executor is the first node's ``executor`` parameter: the suite's
    HotLoop, or rclpy's SingleThreadedExecutor (the nodes' hot-path threads serve then)."""
    monkeypatch.setenv("ROS_DOMAIN_ID", domain_env(21)["ROS_DOMAIN_ID"])
    choice = {"executor": executor}
    rig = ImpactRig(
        controller={**CONTROLLER, **choice},
        simulator=choice,
        processes="paired",
        log_dir=tmp_path,
    )
    try:
        assert rig.simulator is rig.controller  # one process
        peaks = _peaks(rig, 3)
    finally:
        rig.close()
    assert peaks == [reference] * 3  # bit for bit
    log = (tmp_path / "impact_container.log").read_text()
    served = "HotLoop" if executor == "hot_loop" else "SingleThreadedExecutor"
    assert f"[impact_sim]: served by {served}" in log
    assert f"[impact_controller]: served by {served}" in log


def test_an_unknown_node_list_is_refused() -> None:
    for argv, reason in (
        ([], "no node named"),
        (["impact_sim", "nope"], "unknown node 'nope'"),
        (["impact_sim", "impact_sim"], "named twice"),
        (["/left/impact_sim", "/left/impact_sim"], "named twice"),
        (["left/impact_sim"], "bad namespace 'left'"),
        (["/left/9/impact_sim"], "bad namespace '/left/9'"),
        (["/left/impact_simulator"], "unknown node 'impact_simulator'"),
        (["--ros-args", "-p", "x:=1"], "no node named"),
    ):
        with pytest.raises(ValueError, match=re.escape(reason)):
            parse_nodes(argv)
    assert parse_nodes(["impact_controller", "impact_sim", "--ros-args"]) == [
        ("", "impact_controller"),
        ("", "impact_sim"),
    ]
    # two arms in one process: the same node kinds in two namespaces
    assert parse_nodes(["/left/impact_sim", "/right/impact_sim", "/a/b/impact_planner"]) == [
        ("/left", "impact_sim"),
        ("/right", "impact_sim"),
        ("/a/b", "impact_planner"),
    ]
    out = subprocess.run(
        [str(executable_path("impact_bringup", "impact_container")), "impact_simulator"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and "unknown node 'impact_simulator'" in out.stderr


def test_a_node_refusing_its_parameters_ends_the_container_with_2(tmp_path) -> None:
    overrides = {"impact_controller": {"kd": [-1.0, 1.0, 1.0]}}
    proc = container_process(
        PAIRED, overrides, tmp_path / "p.yaml", env=domain_env(22), log_path=tmp_path / "log"
    )
    with proc:
        code = proc.process.wait(timeout=60)
    assert code == 2
    assert "[ERROR] invalid parameters" in (tmp_path / "log").read_text()


def test_a_killed_container_is_reported_as_both_of_its_nodes(tmp_path) -> None:
    suite = Suite(tmp_path, env=domain_env(23), composed=PAIRED)
    with suite:
        assert suite.processes["impact_sim"] is suite.processes["impact_controller"]
        assert suite.processes["impact_planner"] is not suite.processes["impact_sim"]
        assert suite.shares_process("impact_sim") == ["impact_controller"]
        assert dead_nodes_error(suite) is None
        suite.processes["impact_sim"].kill()
        error = str(dead_nodes_error(suite))
        assert suite.dead() == ["impact_sim", "impact_controller"]
    assert "impact_sim (killed by signal 9, in one process with impact_controller)" in error
    assert "impact_controller (killed by signal 9, in one process with impact_sim)" in error
    assert "impact_planner" not in error
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "impact_planner.log",
        "impact_sim+impact_controller.log",
        "impact_sim+impact_controller.params.yaml",
    ]
