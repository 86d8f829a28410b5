"""Fault injection, bad parameters: at start through the executables, at run time through the
parameter services (what ``ros2 param set`` calls).

At start each executable gets a params file with one mistake; it must exit non-zero (2) and say
which parameter is wrong. The processes of one test run side by side, so the whole table costs
about one start-up. At run time a refused value must come back with a reason and leave the old
value in place, both in the parameter and in what the node computes with.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from impact_common.processes import NodeProcess
from impact_common.spin import EXIT_BAD_PARAMETERS
from impact_common.testing import wait_for

TIMEOUT = 60.0
NODE_OF = {"impact_sim": "impact_sim", "impact_control": "impact_controller"}
EXECUTABLE_OF = {
    "impact_sim": "simulator",
    "impact_control": "impact_controller",
    "impact_planner": "impact_planner",
}

# (package, parameter, bad value, words the message must contain)
BAD_START = [
    ("impact_sim", "wall_stiffness", "stiff", "wall_stiffness: wrong type"),
    ("impact_sim", "wall_stiffness", -1.0e5, "wall_stiffness: must be > 0"),
    ("impact_sim", "initial_position_deg", [60.0, -60.0], "initial_position_deg: must have 3"),
    ("impact_sim", "mode", "fast", "mode: must be one of realtime, lockstep"),
    ("impact_sim", "contact_model", "rubber", "contact_model: must be one of"),
    ("impact_sim", "wall_stiffness", 1.0e9, "RK4 stays accurate for substep <="),
    ("impact_control", "kd", [200.0, 0.0, 100.0], "kd: must be > 0"),
    ("impact_control", "kd", [200.0, -150.0, 100.0], "kd: must be > 0"),
    ("impact_control", "kd", "high", "kd: wrong type"),
    ("impact_control", "h1", [1.0, 2.0], "h1: wrong type"),
    ("impact_control", "activation", "sometimes", "activation: must be one of"),
    ("impact_planner", "kd", [200.0, 150.0], "kd"),
    ("impact_planner", "wall_stiffness", -1.0, "wall_stiffness"),
]


def test_bad_start_parameters_exit_non_zero_with_a_clear_message(tmp_path: Path) -> None:
    started = []
    for i, (package, name, value, words) in enumerate(BAD_START):
        node = NODE_OF.get(package, package)
        params = tmp_path / f"params{i}.yaml"
        params.write_text(yaml.safe_dump({node: {"ros__parameters": {name: value}}}))
        log = tmp_path / f"run{i}.log"
        process = NodeProcess(
            package, EXECUTABLE_OF[package], ["--params-file", str(params)], log_path=log
        )
        started.append((process.start(), log, (package, name, value, words)))
    failures = []
    for process, log, case in started:
        try:
            code = process.process.wait(timeout=TIMEOUT)
        finally:
            process.stop()
        text = log.read_text()
        if code != EXIT_BAD_PARAMETERS or case[3] not in text:
            failures.append((case, code, text[-600:]))
    assert not failures, failures


class ParamClient(Node):
    def __init__(self, context) -> None:
        super().__init__("fault_param_client", context=context)
        self.clients_by_node = {
            name: AsyncParameterClient(self, name) for name in ("impact_controller", "impact_sim")
        }

    @staticmethod
    def _answer(call):
        # a request sent before the reply path matched can go unanswered: ask again (idempotent)
        for _ in range(3):
            future = call()
            if wait_for(future.done, TIMEOUT / 3):
                return future.result()
            future.cancel()
        raise AssertionError("parameter service did not answer three requests")

    def set(self, node: str, name: str, value: object):
        client = self.clients_by_node[node]
        assert client.wait_for_services(TIMEOUT)
        return self._answer(lambda: client.set_parameters([Parameter(name, value=value)])).results[
            0
        ]

    def get(self, node: str, name: str) -> object:
        client = self.clients_by_node[node]
        assert client.wait_for_services(TIMEOUT)
        return parameter_value_to_python(
            self._answer(lambda: client.get_parameters([name])).values[0]
        )


RUNTIME_BAD = [
    ("impact_controller", "h1", -1.0, "h1: must be >= 0"),
    ("impact_controller", "h1", math.nan, "h1: must be finite"),
    ("impact_controller", "h2", math.inf, "h2: must be finite"),
    ("impact_controller", "h1", "strong", "Wrong parameter type"),
    ("impact_controller", "kd", [200.0, 150.0], "kd: must have 3 values"),
    ("impact_controller", "kd", [200.0, 0.0, 100.0], "kd: must be > 0"),
    ("impact_controller", "torque_limit", [10.0, -1.0, 10.0], "torque_limit: must be > 0"),
    ("impact_controller", "activation", "sometimes", "activation: must be one of"),
    ("impact_sim", "wall_stiffness", 1.0, "read-only"),
    ("impact_sim", "mode", "lockstep", "read-only"),
]


@pytest.fixture
def running(ros_context, spinner_factory, tmp_path):
    processes = [
        NodeProcess("impact_control", "impact_controller", log_path=tmp_path / "ctrl.log"),
        NodeProcess(
            "impact_sim", "simulator", ["-p", "mode:=lockstep"], log_path=tmp_path / "sim.log"
        ),
    ]
    for process in processes:
        process.start()
    client = ParamClient(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(client)
    spinner = spinner_factory(executor)
    yield client, processes
    for process in processes:
        process.stop()
    spinner.stop()  # before its node goes (a node destroyed mid-spin races)
    client.destroy_node()


def test_runtime_parameters_refused_with_reason_and_old_value_kept(running) -> None:
    client, processes = running
    for node, name, value, words in RUNTIME_BAD:
        old = client.get(node, name)
        result = client.set(node, name, value)
        assert not result.successful, (node, name, value)
        assert words in result.reason, (name, value, result.reason)
        assert client.get(node, name) == old, (name, value)
    # a good value is still taken afterwards, and nobody died
    assert client.set("impact_controller", "h1", 2.5).successful
    assert client.get("impact_controller", "h1") == 2.5
    assert all(p.running() for p in processes)
