"""Lockstep on demand (issue 22): paused until asked, /impact_sim/run, a reset's run_duration.

The simulator in lockstep and the real controller in one process: left alone nothing steps
(the controller answers the start state once, then the pair idles); a run of N steps takes
exactly N and the last state says paused; a reset runs its run_duration; a bad request and a
run in realtime mode are refused and change nothing.
"""

from __future__ import annotations

import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from impact_common.testing import Spinner, wait_for
from impact_interfaces.msg import ContactState
from impact_interfaces.srv import ResetSimulation, RunSimulation
from impact_sim.simulator_node import SimulatorNode

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

TIMEOUT = 20.0
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def rig(ros_context, lockstep_nodes):
    controller, sim = lockstep_nodes(ros_context, activation=None)
    probe = Node("lockstep_run_probe", context=ros_context)
    contacts: list[ContactState] = []
    probe.create_subscription(ContactState, "/impact_sim/contact", contacts.append, QOS)
    run = probe.create_client(RunSimulation, "/impact_sim/run")
    reset = probe.create_client(ResetSimulation, "/impact_sim/reset")
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (controller, sim, probe):
        executor.add_node(node)
    with Spinner(executor):
        assert wait_for(run.service_is_ready, TIMEOUT) and wait_for(reset.service_is_ready, TIMEOUT)

        def call(client, request):
            future = client.call_async(request)
            assert wait_for(future.done, TIMEOUT)
            return future.result()

        yield sim, controller, contacts, lambda r: call(run, r), lambda r: call(reset, r)
    executor.shutdown()
    for node in (probe, sim, controller):
        node.destroy_node()


def test_paused_until_asked_then_runs_exactly_what_was_asked(rig) -> None:
    sim, controller, contacts, run, _reset = rig
    assert wait_for(lambda: controller.commands_sent >= 1, TIMEOUT)  # the start state answered
    # left alone for 0.3 s, well inside the controller's 0.5 s state timeout (its zero-torque
    # timeout answer would be a second command, and is not what this checks)
    time.sleep(0.3)
    assert sim.stepper.steps == 0 and controller.commands_sent == 1  # left alone: idle
    answer = run(RunSimulation.Request(steps=25))
    assert answer.success, answer.message
    assert (answer.pause_at.sec, answer.pause_at.nanosec) == (0, 25_000_000)
    assert wait_for(lambda: sim.stepper.steps == 25, TIMEOUT)
    time.sleep(0.3)
    assert sim.stepper.steps == 25 and controller.commands_sent == 26
    assert wait_for(lambda: contacts and contacts[-1].header.stamp.nanosec == 25_000_000, TIMEOUT)
    assert contacts[-1].paused and not any(c.paused for c in contacts[1:-1])
    assert run(RunSimulation.Request(until=0.0401)).success
    assert wait_for(lambda: sim.stepper.steps == 41, TIMEOUT)
    assert run(RunSimulation.Request(duration=0.005)).success
    assert wait_for(lambda: sim.stepper.steps == 46, TIMEOUT)
    assert sim.timeout_steps == 0  # (a stall, a wall-clock wait, would only cost time)


def test_a_reset_runs_its_duration_and_bad_runs_change_nothing(rig) -> None:
    sim, _controller, _contacts, run, reset = rig
    answer = reset(ResetSimulation.Request(run_duration=0.01))
    assert answer.success, answer.message
    start = (answer.header.stamp.sec * 1_000_000_000 + answer.header.stamp.nanosec) // 1_000_000
    assert wait_for(lambda: sim.stepper.steps == start + 10, TIMEOUT), (sim.stepper.steps, start)
    time.sleep(0.3)
    assert sim.stepper.steps == start + 10  # then paused
    stay = reset(ResetSimulation.Request(run_duration=-1.0))
    assert stay.success
    paused_at = sim.stepper.steps
    for bad in (
        RunSimulation.Request(steps=3, duration=1.0),
        RunSimulation.Request(duration=-1.0),
        RunSimulation.Request(until=float("inf")),
    ):
        answer = run(bad)
        assert not answer.success and answer.message.startswith("run refused"), answer.message
    time.sleep(0.3)
    assert sim.stepper.steps == paused_at


def test_realtime_refuses_a_run(ros_context) -> None:
    sim = SimulatorNode(
        context=ros_context, parameter_overrides=[Parameter("marker_rate", value=0.0)]
    )
    probe = Node("lockstep_run_probe_rt", context=ros_context)
    client = probe.create_client(RunSimulation, "/impact_sim/run")
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(probe)
    try:
        with Spinner(executor):  # stopped before anything is destroyed
            assert wait_for(client.service_is_ready, TIMEOUT)
            future = client.call_async(RunSimulation.Request(steps=5))
            assert wait_for(future.done, TIMEOUT)
        assert not future.result().success and "realtime" in future.result().message
    finally:
        executor.shutdown()
        probe.destroy_node()
        sim.destroy_node()
