"""impact_common.hot_loop: the private rclpy API it rests on, and what it must keep serving.

- The private rclpy names and behaviours HotLoop uses are checked one by one against the
  installed rclpy; a failure names what changed and points at the fallback
  (``executor:=single_threaded``).
- Services, timers, parameter changes, guard conditions, tasks and coroutine callbacks are
  served while hot messages flow without a pause (the in-process lockstep loop: a message is
  always waiting), entities added and removed while spinning are picked up, and a callback that
  raises is counted while the loop goes on.

No timing assertions (speed is bench/bench_system.py's business).
"""

from __future__ import annotations

import contextlib
import inspect
import threading
import time
from collections.abc import Iterator

import pytest
import rclpy
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from std_msgs.msg import Int32

from impact_common.hot_loop import EXECUTOR_PARAMETER, HotLoop, executor_for, take_newest
from impact_common.params import ParameterConfigError, declare_parameters
from impact_common.testing import Spinner, wait_for

# wall-clock timing (realtime rates, timeouts, a loaded machine of its own): never beside
# another test (scripts/run_tests.py runs the serial ones after the parallel phase)
pytestmark = pytest.mark.serial

TIMEOUT = 20.0
FALLBACK = (
    "the installed rclpy changed private API that impact_common.hot_loop uses; run the nodes "
    "with -p executor:=single_threaded and adapt hot_loop.py and kept_wait_set.py"
)
QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)


def _rclpy_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    for dist in ("ros-jazzy-rclpy", "ros-rclpy", "rclpy"):
        try:
            return f"{dist} {version(dist)}"
        except PackageNotFoundError:
            continue
    return "unknown rclpy"


# --- the private API -----------------------------------------------------------------------
def test_private_rclpy_api_is_what_hot_loop_expects(ros_context) -> None:
    where = f"{_rclpy_version()}: {FALLBACK}"
    for name in ("_guard", "_sigint_gc", "_tasks", "_tasks_lock", "_is_shutdown", "_context"):
        executor = SingleThreadedExecutor(context=ros_context)
        assert hasattr(executor, name), f"Executor.{name} is gone ({where})"
    executor = SingleThreadedExecutor(context=ros_context)
    assert isinstance(executor._guard, GuardCondition), where
    assert isinstance(executor._tasks, list) and executor._is_shutdown is False, where
    params = inspect.signature(Executor.wait_for_ready_callbacks)
    assert "kwargs" in params.parameters, f"wait_for_ready_callbacks signature ({where})"
    assert "timeout_sec" in inspect.signature(Executor._wait_for_ready_callbacks).parameters
    for name in (
        "clear_entities",
        "add_subscription",
        "add_timer",
        "add_client",
        "add_service",
        "add_guard_condition",
        "wait",
        "get_ready_entities",
        "is_ready",
        "destroy_when_not_in_use",
    ):
        assert hasattr(_rclpy.WaitSet, name), f"_rclpy.WaitSet.{name} is gone ({where})"
    assert Subscription.CallbackType.MessageOnly is not Subscription.CallbackType.WithMessageInfo
    executor.shutdown()

    node = Node("hot_loop_api_probe", context=ros_context)
    try:
        got: list[int] = []
        sub = node.create_subscription(Int32, "/hot_loop_api", lambda m: got.append(m.data), QOS)
        assert sub._callback_type is Subscription.CallbackType.MessageOnly, where
        assert sub.msg_type is Int32 and sub.raw is False, where
        ticks: list[int] = []
        timer = node.create_timer(0.001, lambda: ticks.append(1))
        guard = node.create_guard_condition(lambda: None)
        assert guard._executor_triggered is False, f"GuardCondition._executor_triggered ({where})"
        pub = node.create_publisher(Int32, "/hot_loop_api", QOS)
        assert wait_for(lambda: pub.get_subscription_count() >= 1, TIMEOUT)
        pub.publish(Int32(data=7))

        # the sequence HotLoop runs: a kept wait set, cleared and refilled, waited on, read
        with sub.handle, timer.handle, guard.handle, ros_context.handle:
            ws = _rclpy.WaitSet(1, 1, 1, 0, 0, 0, ros_context.handle)
            for _ in range(2):  # the same wait set serves twice
                ws.clear_entities()
                assert ws.add_subscription(sub.handle) == 0, where
                assert ws.add_timer(timer.handle) == 0, where
                assert ws.add_guard_condition(guard.handle) == 0, where
                guard.trigger()
                ws.wait(int(TIMEOUT * 1e9))
                assert ws.get_ready_entities("guard_condition") == [guard.handle.pointer], where
                assert isinstance(ws.is_ready("subscription", 0), bool), where
                assert ws.get_ready_entities("service") == [], where
            deadline = time.monotonic() + TIMEOUT
            taken = None
            while taken is None and time.monotonic() < deadline:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            assert taken is not None and len(taken) == 2, f"take_message ({where})"
            assert isinstance(taken[0], Int32) and taken[0].data == 7, where
            assert sub.handle.take_message(sub.msg_type, sub.raw) is None, where
            time.sleep(0.002)
            assert timer.handle.is_timer_ready(), f"Timer handle is_timer_ready ({where})"
            timer.handle.call_timer()
            ws.destroy_when_not_in_use()
        # the public helper built on the same call
        pub.publish(Int32(data=8))
        newest: list[Int32] = []
        assert wait_for(lambda: newest.append(take_newest(sub)) or newest[-1] is not None, TIMEOUT)
        assert newest[-1].data == 8 and take_newest(sub) is None
        assert got == []  # nothing was dispatched: the messages were taken directly
    finally:
        node.destroy_node()


def test_executor_parameter_selects_the_fallback(ros_context) -> None:
    nodes = []
    try:
        for value, expected in (("hot_loop", HotLoop), ("single_threaded", SingleThreadedExecutor)):
            node = Node(
                f"hot_loop_choice_{value}",
                context=ros_context,
                parameter_overrides=[Parameter("executor", value=value)],
            )
            nodes.append(node)
            declare_parameters(node, (EXECUTOR_PARAMETER,))
            assert executor_for(node) is expected
        bare = Node("hot_loop_choice_none", context=ros_context)
        nodes.append(bare)
        assert executor_for(bare) is HotLoop
        with pytest.raises(ParameterConfigError, match="executor"):
            node = Node(
                "hot_loop_choice_bad",
                context=ros_context,
                parameter_overrides=[Parameter("executor", value="events")],
            )
            nodes.append(node)
            declare_parameters(node, (EXECUTOR_PARAMETER,))
    finally:
        for node in nodes:
            node.destroy_node()


# --- serving -------------------------------------------------------------------------------
class Side(Node):
    """Everything that is not a hot message: a timer, a guard condition, a coroutine callback,
    a parameter with an on-set callback, and a subscription that raises."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("hot_loop_side", **kwargs)
        self.ticks = 0
        self.guard_calls = 0
        self.coroutine_calls = 0
        self.raising_calls = 0
        self.declare_parameter("gain", 1.0)
        self.create_timer(0.01, self._tick)
        self.guard = self.create_guard_condition(self._on_guard)
        self.create_subscription(Int32, "/hot_loop_coroutine", self._on_coroutine, QOS)
        self.create_subscription(Int32, "/hot_loop_raise", self._on_raise, QOS)

    def _tick(self) -> None:
        self.ticks += 1

    def _on_guard(self) -> None:
        self.guard_calls += 1

    async def _on_coroutine(self, msg: Int32) -> None:
        self.coroutine_calls += 1

    def _on_raise(self, msg: Int32) -> None:
        self.raising_calls += 1
        raise RuntimeError(f"bad message {msg.data}")


def _call(client, request):
    assert client.wait_for_service(timeout_sec=TIMEOUT)
    future = client.call_async(request)
    assert wait_for(future.done, TIMEOUT)
    return future.result()


def test_everything_is_served_while_hot_messages_flow(lockstep_rig) -> None:
    """The lockstep loop keeps a hot message waiting at every instant; nothing else starves."""

    class Probe(Node):
        def __init__(self, context: object) -> None:
            super().__init__("hot_loop_probe", context=context)
            from impact_interfaces.srv import ResetSimulation

            self.reset_client = self.create_client(ResetSimulation, "/impact_sim/reset")

    with lockstep_rig(Probe) as (controller, sim, _probe, executor):
        assert isinstance(executor, HotLoop)
        context = controller.context
        side = Side(context=context)
        executor.add_node(side)  # added while spinning
        client = Node("hot_loop_client", context=context)
        client_executor = SingleThreadedExecutor(context=context)
        client_executor.add_node(client)
        try:
            with Spinner(client_executor):
                assert wait_for(lambda: controller.commands_sent > 200, TIMEOUT)
                steps = sim.stepper.steps
                # parameter services and the on-set / post-set callbacks of the controller
                result = _call(
                    client.create_client(SetParameters, "/impact_controller/set_parameters"),
                    SetParameters.Request(
                        parameters=[Parameter("h1", value=0.25).to_parameter_msg()]
                    ),
                )
                assert result.results[0].successful, result.results[0].reason
                assert wait_for(lambda: controller.law.h1 == 0.25, TIMEOUT)
                got = _call(
                    client.create_client(GetParameters, "/hot_loop_side/get_parameters"),
                    GetParameters.Request(names=["gain"]),
                )
                assert got.values[0].double_value == 1.0
                # a timer, a guard condition, a task, a coroutine subscription callback
                assert wait_for(lambda: side.ticks >= 5, TIMEOUT)
                side.guard.trigger()
                assert wait_for(lambda: side.guard_calls == 1, TIMEOUT)
                task_ran = threading.Event()
                executor.create_task(task_ran.set)
                assert task_ran.wait(TIMEOUT)
                pub_co = client.create_publisher(Int32, "/hot_loop_coroutine", QOS)
                pub_bad = client.create_publisher(Int32, "/hot_loop_raise", QOS)
                assert wait_for(lambda: pub_co.get_subscription_count() >= 1, TIMEOUT)
                assert wait_for(lambda: pub_bad.get_subscription_count() >= 1, TIMEOUT)
                for k in range(3):
                    pub_co.publish(Int32(data=k))
                    pub_bad.publish(Int32(data=k))
                    time.sleep(0.05)
                assert wait_for(lambda: side.coroutine_calls >= 1, TIMEOUT)
                # a raising callback is counted; the loop (and the raising subscription) go on
                assert wait_for(lambda: side.raising_calls >= 2, TIMEOUT)
                assert executor.callback_errors >= 2
                assert executor.callback_errors == side.raising_calls
                # an entity destroyed while spinning is let go; the loop keeps stepping
                timers = list(side.timers)
                side.destroy_timer(timers[0])
                ticks = side.ticks
                assert wait_for(lambda: sim.stepper.steps > steps + 500, TIMEOUT)
                time.sleep(0.1)
                assert side.ticks <= ticks + 1
                # the lockstep loop itself went on: every step answered, none on timeout
                assert sim.timeout_steps == 0
        finally:
            executor.remove_node(side)
            client_executor.shutdown()
            client.destroy_node()
            side.destroy_node()


@contextlib.contextmanager
def _loop_with_node(context: object, name: str) -> Iterator[tuple[Node, HotLoop]]:
    """An empty node ``name`` and a HotLoop serving it; shut down and destroyed at the end."""
    node = Node(name, context=context)
    executor = HotLoop(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()


def test_spin_until_future_complete_and_shutdown_from_another_thread(ros_context) -> None:
    with _loop_with_node(ros_context, "hot_loop_future") as (node, executor):
        future = executor.create_task(lambda: 42)
        executor.spin_until_future_complete(future, timeout_sec=TIMEOUT)
        assert future.done() and future.result() == 42
        node.create_timer(0.005, lambda: None)
        stopper = threading.Timer(0.3, executor.shutdown)
        stopper.start()
        started = time.monotonic()
        executor.spin()  # returns once shut down (no handle is kept after it)
        assert time.monotonic() - started < TIMEOUT
        stopper.join()


def test_external_shutdown_ends_spin(ros_context) -> None:
    with _loop_with_node(ros_context, "hot_loop_external") as (_node, executor):
        stopper = threading.Timer(0.3, lambda: rclpy.try_shutdown(context=ros_context))
        stopper.start()
        try:
            # the context's shutdown wakes the wait and ends spin (as rclpy's executors do,
            # with ExternalShutdownException, which run_node takes as a normal end)
            with contextlib.suppress(ExternalShutdownException):
                executor.spin()
            assert not ros_context.ok()
        finally:
            stopper.join()
