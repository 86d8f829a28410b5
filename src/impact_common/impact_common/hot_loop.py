"""The hot-path serving loop: one wait set, built once, serving the nodes' messages and timers.

The suite's 1 kHz nodes (simulator, controller) do "take the newest message, compute, publish".
rclpy's :class:`~rclpy.executors.SingleThreadedExecutor` spends more CPU than that work on each
callback: it gathers every entity of every node, enters each handle, builds a new
``rcl_wait_set``, waits, and then wraps the callback in a ``Task`` coroutine. :class:`HotLoop`
keeps one ``rcl_wait_set`` and one list of entered handles for as long as the set of entities
does not change, and per wake-up only re-adds the handles (``rcl_wait`` clears the slots of
entities that are not ready), waits, and calls ready subscription and timer callbacks directly:

- **hot** (served directly from the loop's wait set): every subscription and timer whose
  callback is a plain function. The registered callback object (``sub.callback``,
  ``timer.callback``) is called, so a guard wrapped around it at registration stays in force;
- **everything else** — services (the parameter services, ``/impact_sim/reset``), clients,
  guard conditions, coroutine callbacks, tasks and the QoS-event waitables — is served by the
  ordinary :class:`~rclpy.executors.Executor` machinery, called when one of them is ready in the
  loop's wait set (services, clients and guard conditions are in it), and at least every
  :data:`HOUSEKEEPING_PERIOD` for the waitables, which are not.

After a hot callback, the hot subscriptions are taken from once more without a wait (up to
:data:`CHAIN_LIMIT` rounds): with both nodes in one process the callback's publication is
already waiting in the other node's subscription (the in-process lockstep hand-over).

A callback that raises is logged (rate-limited), counted in :attr:`HotLoop.callback_errors`,
and the loop goes on: one bad callback never ends the process.

The wait set and the entered handles are built by the base class
(:mod:`.kept_wait_set`). The handles stay entered (in use) while the wait set is kept: a node
or entity destroyed meanwhile is destroyed when the loop lets go of it, at its next wake-up or
at :meth:`HotLoop.shutdown` — shut the loop down before destroying its nodes from another
thread.

This module and :mod:`.kept_wait_set` are the only ones of the suite that use private rclpy
API beyond ``_rclpy.WaitSet`` and ``RCLError`` (also in :mod:`.hot_path`, :mod:`.spin`)
(rclpy 7.1.x, Jazzy): ``Executor._guard``, ``._sigint_gc``, ``._tasks``, ``._tasks_lock``,
``._is_shutdown``, ``Subscription._callback_type``, ``GuardCondition._executor_triggered``,
``_rclpy.WaitSet`` and the entity handles' ``take_message``, ``call_timer``,
``is_timer_ready``. ``test/test_hot_loop.py`` checks each of them against the installed rclpy
and fails naming the one that changed. :data:`EXECUTOR_PARAMETER`
(``executor:=single_threaded``) selects rclpy's SingleThreadedExecutor instead, the fallback
when the private API moves.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from rclpy.executors import (
    ConditionReachedException,
    Executor,
    ExternalShutdownException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
    TimeoutObject,
)
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.subscription import Subscription

from .kept_wait_set import KeptWaitSetExecutor
from .params import ParamSpec, one_of

#: Longest wall time [s] between two passes of the ordinary machinery (QoS-event waitables).
HOUSEKEEPING_PERIOD = 0.2

#: Most ordinary callbacks run in one pass before the hot entities are waited on again.
ORDINARY_BUDGET = 16

#: Most rounds of taking hot messages without a wait after a callback served one (in-process
#: hand-overs); then the wait set is waited on again, so services and timers get their turn.
CHAIN_LIMIT = 8

#: Seconds between two log lines about failing callbacks.
ERROR_LOG_PERIOD = 2.0

EXECUTORS = ("hot_loop", "single_threaded")

#: The node parameter that selects the executor of :func:`impact_common.spin.run_node`.
EXECUTOR_PARAMETER = ParamSpec(
    "executor",
    "hot_loop",
    "hot_loop: impact_common.hot_loop.HotLoop (one wait set built once, messages and timers "
    "served directly); single_threaded: rclpy's SingleThreadedExecutor (the fallback)",
    checks=(one_of(*EXECUTORS),),
)


def take_newest(subscription: Subscription) -> Any | None:
    """The message waiting in ``subscription``'s queue (the newest of a depth-1 queue), or None.

    For a node that reads a second input inside the callback of its first (the controller takes
    the wall wrench in its joint-state callback): no wait set, no executor wake-up.
    """
    handle = subscription.handle
    with handle:
        taken = handle.take_message(subscription.msg_type, subscription.raw)
    return None if taken is None else taken[0]


class HotLoop(KeptWaitSetExecutor):
    """A single-threaded executor that serves subscriptions and timers from one kept wait set
    (:class:`~impact_common.kept_wait_set.KeptWaitSetExecutor`).

    Use it like rclpy's SingleThreadedExecutor (``add_node``, ``spin``, ``spin_once``,
    ``spin_until_future_complete``, ``shutdown``); call it from one thread only.

    Args:
        context: the rclpy context (default: the global one).
        housekeeping_period: at least this often [s] the ordinary machinery runs once, for the
            entities that are not in the loop's wait set (QoS-event waitables).

    Attributes:
        callback_errors: callbacks that raised since the start (each logged, rate-limited).
        rebuilds: times the wait set was built (node or entity added or removed).
        serves_hot_paths: True: the hot subscriptions of its nodes'
            :class:`~impact_common.hot_path.HotPath` are served here, their threads stand by.
    """

    serves_hot_paths = True

    def __init__(
        self,
        *,
        context: object | None = None,
        housekeeping_period: float = HOUSEKEEPING_PERIOD,
    ) -> None:
        super().__init__(context=context)
        self._housekeeping_period = float(housekeeping_period)
        self._next_housekeeping = 0.0
        self._spin_lock = threading.Lock()
        self._logger = get_logger("hot_loop")
        self._last_error_log = -float("inf")
        self.callback_errors = 0

    # --- serving -------------------------------------------------------------------------
    def _failed(self, what: object, exc: BaseException) -> None:
        """Count and log (rate-limited) a callback that raised; the loop goes on."""
        self.callback_errors += 1
        now = time.monotonic()
        if now - self._last_error_log >= ERROR_LOG_PERIOD:
            self._last_error_log = now
            self._logger.error(
                f"callback of {what} raised {type(exc).__name__}: {exc} "
                f"({self.callback_errors} callback errors so far); serving on"
            )

    def _pending_tasks(self) -> bool:
        """True when a task (``create_task``, a coroutine callback) waits to run."""
        return any(not task.done() for task, _entity, _node in self._tasks)

    def _serve_ordinary(self) -> None:
        """Run what is ready for the ordinary machinery (services, clients, tasks, waitables)."""
        self._next_housekeeping = time.monotonic() + self._housekeeping_period
        for _ in range(ORDINARY_BUDGET):
            try:
                handler, entity, _node = self.wait_for_ready_callbacks(timeout_sec=0.0)
            except (TimeoutException, ShutdownException, ConditionReachedException):
                break
            handler()
            exc = handler.exception()
            if exc is not None:
                self._failed(entity, exc)
        with self._tasks_lock:  # drop the finished ones now, not at the next ordinary pass
            self._tasks = [t for t in self._tasks if not t[0].done()]
        # Its wait may have taken a trigger of the executor's guard condition that meant "an
        # entity was added or removed": build anew when the entities differ.
        if self._signature() != self._built_from:
            self._dirty = True

    def _any_ready(self, kind: str, indices: tuple[int, ...]) -> bool:
        return bool(indices) and any(self._wait_set.is_ready(kind, i) for i in indices)

    def _dispatch(
        self, sub: Subscription, handle: Any, msg_type: type, raw: bool, message_only: bool
    ) -> bool:
        """Take one message of a hot subscription and call its callback; False if none."""
        taken = handle.take_message(msg_type, raw)
        if taken is None:
            return False
        try:
            if message_only:
                sub.callback(taken[0])
            else:
                sub.callback(*taken)
        except Exception as exc:  # counted, logged, the loop goes on
            self._failed(sub.topic_name, exc)
        return True

    def _spin_once(self, timeout_ns: int) -> None:
        if self._is_shutdown:
            self._release()
            return
        if self._dirty:
            if not self._context.ok():
                raise ExternalShutdownException()
            self._rebuild()
        ws = self._wait_set
        ws.clear_entities()
        for h in self._sub_handles:
            ws.add_subscription(h)
        for h in self._timer_handles:
            ws.add_timer(h)
        for h in self._client_handles:
            ws.add_client(h)
        for h in self._service_handles:
            ws.add_service(h)
        for h in self._guard_handles:
            ws.add_guard_condition(h)
        housekeeping_ns = max(0, int((self._next_housekeeping - time.monotonic()) * 1e9))
        try:
            ws.wait(housekeeping_ns if timeout_ns < 0 else min(timeout_ns, housekeeping_ns))
        except RuntimeError:  # rcl refuses to wait once the context is shut down
            if not self._context.ok():
                raise ExternalShutdownException() from None
            raise
        if self._is_shutdown:
            self._release()
            return

        ordinary = time.monotonic() >= self._next_housekeeping or (
            bool(self._tasks) and self._pending_tasks()
        )
        guards_ready = ws.get_ready_entities("guard_condition")
        if guards_ready:
            # the context's shutdown and SIGINT wake the wait through a guard condition
            if not self._context.ok():
                raise ExternalShutdownException()
            for pointer in guards_ready:
                if pointer == self._guard_pointer:
                    # A node or entity was added or removed (build anew before serving
                    # anything: a destroyed entity is not called once more), a task was
                    # created, or an ordinary callback finished.
                    self._dirty = self._dirty or self._signature() != self._built_from
                    ordinary = ordinary or self._pending_tasks()
                elif pointer in self._node_guards:
                    self._node_guards[pointer]._executor_triggered = True
                    ordinary = True
            if self._dirty:
                if ordinary:
                    self._serve_ordinary()
                return

        is_ready = ws.is_ready
        for index, timer, handle in self._hot_timers:
            if is_ready("timer", index) and handle.is_timer_ready():
                try:
                    handle.call_timer()
                    timer.callback()
                except Exception as exc:  # counted, logged, the loop goes on
                    self._failed(timer, exc)
        served = False
        for index, sub, handle, msg_type, raw, message_only in self._hot_subs:
            if is_ready("subscription", index):
                served = self._dispatch(sub, handle, msg_type, raw, message_only) or served
        # A callback's publication may be waiting already in another hot subscription (nodes in
        # one process: the lockstep hand-over). Take it without another wait, a few times.
        for _ in range(CHAIN_LIMIT if served else 0):
            served = False
            for _index, sub, handle, msg_type, raw, message_only in self._hot_subs:
                served = self._dispatch(sub, handle, msg_type, raw, message_only) or served
            if not served:
                break
        if not ordinary:
            ordinary = bool(
                (self._service_handles and ws.get_ready_entities("service"))
                or (self._client_handles and ws.get_ready_entities("client"))
                or self._any_ready("subscription", self._cold_sub_indices)
                or self._any_ready("timer", self._cold_timer_indices)
            )
        if ordinary:
            self._serve_ordinary()

    def spin_once(self, timeout_sec: float | TimeoutObject | None = None) -> None:
        """Wait up to ``timeout_sec`` [s] (None: forever) and serve what is ready."""
        if isinstance(timeout_sec, TimeoutObject):
            timeout_sec = timeout_sec.timeout
        timeout_ns = -1 if timeout_sec is None or timeout_sec < 0 else int(timeout_sec * 1e9)
        with self._spin_lock:
            try:
                self._spin_once(timeout_ns)
            except BaseException:
                self._release()  # an interrupted spin holds no handle (destroy_node can proceed)
                raise

    def spin_once_until_future_complete(
        self, future: object, timeout_sec: float | TimeoutObject | None = None
    ) -> None:
        """As :meth:`spin_once`, woken when ``future`` is done."""
        future.add_done_callback(lambda _f: self.wake())
        self.spin_once(timeout_sec)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        """Stop serving; release the wait set and the handles."""
        done = super().shutdown(timeout_sec)
        with self._spin_lock:
            self._release()
        return done


def executor_for(node: Node) -> Callable[[], Executor]:
    """The executor factory that ``node``'s ``executor`` parameter selects (HotLoop if none)."""
    name = (
        node.get_parameter(EXECUTOR_PARAMETER.name).value
        if node.has_parameter(EXECUTOR_PARAMETER.name)
        else EXECUTOR_PARAMETER.default
    )
    return SingleThreadedExecutor if name == "single_threaded" else HotLoop
