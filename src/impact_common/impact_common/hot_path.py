"""A node's hot path on a thread of its own: the 1 kHz loop does not depend on the executor.

The simulator's ``/joint_commands`` and the controller's ``/joint_states`` are the lockstep
hand-over: each message is answered at once by one publication. Served by whatever executor
a user spins the nodes with, the hand-over inherits that executor's latency — rclpy's
MultiThreadedExecutor rebuilds its wait set and schedules a pool thread per callback, and
measured here it ran the in-process lockstep pair at 30–300 steps/s at a full core, against
2 000+ on a kept wait set. A :class:`HotPath` serves a node's hot subscriptions from a thread
that it owns (as ros2_control's controller manager runs its control loop on a thread of its
own while the executor serves the ROS interfaces): a wait set built once, holding only those
subscriptions and a wake-up guard condition, a take and a direct call per message.

The subscriptions live on a hidden helper node that no executor sees, so no executor serves
them twice. Their topics are resolved by the node itself
(:meth:`rclpy.node.Node.resolve_topic_name`: its namespace, its name for ``~``, its own
remaps — global ones and those scoped to its name, ``impact_sim:joint_commands:=/arm/cmd``),
and the helper takes no arguments of its own, so a hot input moves with the node's namespace
and remaps exactly as its other topics do;
everything else of the node (services, timers, parameters) stays with the
user's executor. The thread serves only while the node is spun: while it is in the node list
of the executor it was added to. Removed from it, or that executor shut down, the node's hot
path pauses like every other callback of the node (its depth-1 queues keep the newest
message), and resumes when the node is added again. The suite's own executor,
:class:`~impact_common.hot_loop.HotLoop` (``serves_hot_paths``), serves the hot
subscriptions of its nodes itself, from its kept wait set, and the thread stands by: with both
nodes in one HotLoop the in-process hand-over is a direct chain of calls, as fast as before.

Thread safety comes from the node's :class:`~impact_common.guard.CallbackGuard`: every guarded
callback, here and in the executor, runs under the guard's lock, so the node's callbacks never
run at once, whatever the executor and its threads.

Private rclpy API (rclpy 7.1.x; checked by ``test/test_hot_loop.py``): ``_rclpy.WaitSet`` and
the subscription handle's ``take_message``, as in :mod:`.hot_loop`.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable
from typing import Any

from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

#: Longest wait [s] before the thread checks that its context is still up.
CONTEXT_CHECK_PERIOD = 0.5
#: How often [s] a paused hot path (its node not spun) looks whether it is spun again.
UNSPUN_POLL_PERIOD = 0.02


class HotPath:
    """The hot subscriptions of ``node``, served by a thread of their own.

    Create the subscriptions with :meth:`subscribe` (served) or :meth:`side_input` (taken by
    hand in a served callback, :func:`impact_common.hot_loop.take_newest`), then
    :meth:`start`; :meth:`stop` (from the node's ``destroy_node``) joins the thread and
    destroys the helper node.

    Args:
        node: the node whose hot path this is (its name, namespace and context are used).

    Attributes:
        errors: exceptions that escaped a served callback (each logged; the thread goes on).
    """

    def __init__(self, node: Node) -> None:
        self._node = node
        self._context = node.context
        self.helper = Node(
            f"_{node.get_name()}_hot_path",
            namespace=node.get_namespace(),
            context=node.context,
            start_parameter_services=False,
            enable_rosout=False,
            use_global_arguments=False,
        )
        self._served: list[tuple[Subscription, Callable[[Any], None]]] = []
        self._wake = GuardCondition(None, None, self._context)
        self._stopping = False
        self._thread: threading.Thread | None = None
        self._logger = get_logger(f"{node.get_name()}.hot_path")
        self.errors = 0

    def subscribe(
        self, msg_type: type, topic: str, callback: Callable[[Any], None], qos: QoSProfile
    ) -> Subscription:
        """A subscription whose messages the thread takes and passes to ``callback``; ``topic``
        resolved as the node's own (:meth:`resolved`)."""
        sub = self.helper.create_subscription(msg_type, self.resolved(topic), callback, qos)
        self._served.append((sub, callback))
        return sub

    def side_input(self, msg_type: type, topic: str, qos: QoSProfile) -> Subscription:
        """A subscription nobody waits on: a served callback takes its newest message
        (``topic`` resolved as the node's own, :meth:`resolved`)."""
        return self.helper.create_subscription(
            msg_type, self.resolved(topic), lambda _msg: None, qos
        )

    def resolved(self, topic: str) -> str:
        """``topic`` as the node resolves it: expanded in its namespace (``~``: its name) and
        remapped by its own rules, the global ones and those scoped to its name."""
        return self._node.resolve_topic_name(topic)

    def start(self) -> None:
        """Start serving (once)."""
        if self._thread is None:
            self._context.on_shutdown(self._on_shutdown)
            self._thread = threading.Thread(
                target=self._run, name=f"{self.helper.get_name()}", daemon=True
            )
            self._thread.start()

    @property
    def served(self) -> tuple[Subscription, ...]:
        """The subscriptions this hot path serves (not the side inputs)."""
        return tuple(sub for sub, _ in self._served)

    def spun(self) -> bool:
        """True while the thread is to serve: the node is in the node list of the executor it
        was added to, and that executor does not serve hot paths itself."""
        executor = self._node.executor
        return (
            executor is not None
            and not getattr(executor, "serves_hot_paths", False)
            and self._node in executor.get_nodes()
        )

    def _on_shutdown(self) -> None:
        self._stopping = True
        with contextlib.suppress(Exception):  # the guard condition may be gone already
            self._wake.trigger()

    def stop(self) -> None:
        """Stop the thread, wait for it, destroy the helper node."""
        self._on_shutdown()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        self._thread = None
        self.helper.destroy_node()
        with contextlib.suppress(Exception):
            self._wake.destroy()

    def _run(self) -> None:
        try:
            with contextlib.ExitStack() as held:
                for sub, _ in self._served:
                    held.enter_context(sub.handle)
                held.enter_context(self._wake.handle)
                held.enter_context(self._context.handle)
                self._serve(held)
        except Exception as exc:  # a destroyed handle or context: the node is going away
            if not self._stopping and self._context.ok():
                self._logger.error(f"hot path stopped: {type(exc).__name__}: {exc}")

    def _serve(self, held: contextlib.ExitStack) -> None:
        served = tuple(
            (sub.handle, sub.msg_type, sub.raw, callback) for sub, callback in self._served
        )
        wait_set = _rclpy.WaitSet(len(served), 1, 0, 0, 0, 0, self._context.handle)
        held.callback(wait_set.destroy_when_not_in_use)
        wake = self._wake.handle
        timeout_ns = int(CONTEXT_CHECK_PERIOD * 1e9)
        spun = self.spun
        while not self._stopping:
            if not spun():
                time.sleep(UNSPUN_POLL_PERIOD)
                continue
            wait_set.clear_entities()
            for handle, *_ in served:
                wait_set.add_subscription(handle)
            wait_set.add_guard_condition(wake)
            wait_set.wait(timeout_ns)
            if self._stopping or not self._context.ok():
                return
            if not spun():
                continue  # removed meanwhile: the messages wait for the node to be spun again
            for index, (handle, msg_type, raw, callback) in enumerate(served):
                if not wait_set.is_ready("subscription", index):
                    continue
                taken = handle.take_message(msg_type, raw)
                if taken is None:
                    continue
                try:
                    callback(taken[0])
                except Exception as exc:  # the node's guard catches its own; this is a bug
                    self.errors += 1
                    self._logger.error(
                        f"callback raised {type(exc).__name__}: {exc} ({self.errors} so far)",
                        throttle_duration_sec=2.0,
                    )


def hot_subscriptions(node: Node) -> tuple[Subscription, ...]:
    """The subscriptions of ``node``'s hot path (none for a node without one): what an executor
    that ``serves_hot_paths`` waits on beside the node's own."""
    hot_path = getattr(node, "hot_path", None)
    return hot_path.served if isinstance(hot_path, HotPath) else ()
