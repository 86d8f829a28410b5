"""HotLoop: the in-process lockstep loop runs and both nodes keep serving services.

Simulator (lockstep) and the real controller node in one :class:`HotLoop`, spun in a
background thread; a client node in its own executor calls the simulator's reset service and
the controller's parameter service while the loop runs. No timing assertions.
"""

from __future__ import annotations

from rcl_interfaces.srv import GetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from impact_common.hot_loop import HotLoop
from impact_common.testing import Spinner, wait_for
from impact_interfaces.srv import ResetSimulation

TIMEOUT = 30.0


def _call(client, request, timeout: float = TIMEOUT):
    assert client.wait_for_service(timeout_sec=timeout)
    future = client.call_async(request)
    assert wait_for(future.done, timeout)
    return future.result()


def test_hot_path_loop_steps_and_serves_services(ros_context, lockstep_nodes) -> None:
    controller, sim = lockstep_nodes(ros_context, start_run_duration=1e4)
    client_node = Node("test_hot_path_client", context=ros_context)
    executor = HotLoop(context=ros_context)
    executor.add_node(controller)
    executor.add_node(sim)
    client_executor = SingleThreadedExecutor(context=ros_context)
    client_executor.add_node(client_node)
    try:
        with Spinner(executor), Spinner(client_executor):
            assert wait_for(lambda: controller.commands_sent > 100, TIMEOUT)
            reset = _call(
                client_node.create_client(ResetSimulation, "/impact_sim/reset"),
                ResetSimulation.Request(),
            )
            assert reset.success, reset.message
            params = _call(
                client_node.create_client(GetParameters, "/impact_controller/get_parameters"),
                GetParameters.Request(names=["activation"]),
            )
            assert params.values[0].string_value == "always"
            steps = sim.stepper.steps
            assert wait_for(lambda: sim.stepper.steps > steps + 100, TIMEOUT)
            # every step but the reset's own was answered by a command of the same stamp
            assert controller.commands_sent >= sim.stepper.steps - sim.timeout_steps - 2
    finally:
        executor.shutdown()
        client_executor.shutdown()
        for node in (client_node, sim, controller):
            node.destroy_node()
