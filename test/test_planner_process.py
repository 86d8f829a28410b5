"""The planner as its own process (`ros2 run impact_planner impact_planner`), called over DDS.

The test's client does what `ros2 service call /plan_impact impact_interfaces/srv/PlanImpact
"{contact_point: {x: 2.2, y: -0.4}, wall_normal: {x: -0.6, y: 0.8}, approach_speed: 0.2}"` does
(ros2cli is not on PyPI): wait for the service, send one request, read the answer.
"""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from ament_index_python.packages import get_package_share_directory
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from impact_common.processes import NodeProcess, executable_path
from impact_common.spin import EXIT_BAD_PARAMETERS
from impact_common.testing import wait_for
from impact_dynamics import ArmModel
from impact_dynamics.planning.planner_choice import impact_planner
from impact_interfaces.srv import PlanImpact

TIMEOUT = 60.0


def params_file() -> str:
    return str(Path(get_package_share_directory("impact_planner"), "config", "planner.yaml"))


@pytest.fixture
def client(ros_context, spinner_factory):
    node = Node("planner_process_client", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    spinner = spinner_factory(executor)
    yield node.create_client(PlanImpact, "/plan_impact")
    spinner.stop()  # before its node goes (a node destroyed mid-spin races)
    node.destroy_node()


def test_service_call_from_a_separate_planner_process(client, tmp_path) -> None:
    request = PlanImpact.Request()
    request.contact_point.x, request.contact_point.y = 2.2, -0.4
    request.wall_normal.x, request.wall_normal.y = -0.6, 0.8
    request.criterion = "a_x"
    request.approach_speed = 0.2
    with NodeProcess(
        "impact_planner",
        "impact_planner",
        ["--params-file", params_file()],
        log_path=tmp_path / "planner.log",
    ) as process:
        assert wait_for(client.service_is_ready, TIMEOUT), "service never appeared"
        # service_is_ready turns true when the request reader matched; a request sent before the
        # server matched our response reader is lost without an error, so an unanswered
        # (idempotent) request is sent again.
        future = client.call_async(request)
        deadline = time.monotonic() + TIMEOUT
        while not wait_for(future.done, 2.0) and time.monotonic() < deadline:
            future = client.call_async(request)
        assert future.done(), "no answer"
        response = future.result()
        assert process.running()
        bad = PlanImpact.Request()  # zero normal
        future = client.call_async(bad)
        assert wait_for(future.done, TIMEOUT)
        refused = future.result()
        assert process.running()
        # killed: a client's call is left unanswered and times out cleanly
        process.kill()
        future = client.call_async(request)
        assert not wait_for(future.done, 2.0)
        future.cancel()
    assert response.success, response.message
    plan = impact_planner(ArmModel(), np.array([200.0, 150.0, 100.0])).plan(
        (2.2, -0.4), (-0.6, 0.8), approach_speed=0.2
    )
    np.testing.assert_allclose(response.configuration.position, plan.q, atol=1e-12)
    np.testing.assert_allclose(response.configuration.velocity, plan.dq, atol=1e-12)
    assert response.a_x == pytest.approx(plan.a_x, rel=1e-12)
    assert not refused.success and "wall_normal must be non-zero" in refused.message


def test_bad_start_parameters_exit_non_zero_with_a_message() -> None:
    result = subprocess.run(
        [
            str(executable_path("impact_planner", "impact_planner")),
            "--ros-args",
            "-p",
            "kd:=[200.0, -1.0, 100.0]",
        ],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert result.returncode == EXIT_BAD_PARAMETERS
    assert "kd" in result.stderr and "must be > 0" in result.stderr
