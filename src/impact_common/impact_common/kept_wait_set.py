"""The kept wait set of :class:`~impact_common.hot_loop.HotLoop`: one ``rcl_wait_set`` and the
entered handles of every entity of the executor's nodes, built once and built anew only when
an entity is added or removed.

:class:`KeptWaitSetExecutor` gathers the subscriptions, timers, clients, services and guard
conditions of its nodes (plus the executor's own guard conditions), enters their handles (they
stay in use while the wait set is kept), builds the wait set (no QoS events: the ordinary
machinery serves those waitables), and sorts the subscriptions and timers into **hot** ones
(a plain callback, served directly by the loop, with everything the loop needs per message
unpacked into one tuple) and **cold** ones (a coroutine callback, served by the ordinary
:class:`~rclpy.executors.Executor` machinery). The serving loop itself, which reads these
attributes on every wake-up, is :class:`~impact_common.hot_loop.HotLoop`, a subclass: the state
stays on the one object, so the hot path reads it with no indirection.

Private rclpy API used here (rclpy 7.1.x, Jazzy; checked by ``test/test_hot_loop.py``):
``Executor._guard``, ``._sigint_gc``, ``._context``, ``Subscription._callback_type`` and
``_rclpy.WaitSet``.
"""

from __future__ import annotations

import contextlib
import inspect
from collections.abc import Iterable
from typing import Any

from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription

from .hot_path import hot_subscriptions


def _is_plain(callback: object) -> bool:
    """True when ``callback`` can be called directly (not a coroutine function, not None)."""
    return callback is not None and not inspect.iscoroutinefunction(callback)


class KeptWaitSetExecutor(Executor):
    """An executor that keeps one wait set of its nodes' entities (see the module docstring).

    Its serving is a subclass's (:class:`~impact_common.hot_loop.HotLoop`): per wake-up it
    re-adds the kept handles, waits, and serves ``_hot_subs`` and ``_hot_timers``; it calls
    :meth:`_rebuild` while ``_dirty``, and :meth:`_release` on shutdown.

    Args:
        context: the rclpy context (default: the global one).

    Attributes:
        rebuilds: times the wait set was built (node or entity added or removed).
    """

    def __init__(self, *, context: object | None = None) -> None:
        super().__init__(context=context)
        self.rebuilds = 0
        self._dirty = True
        self._built_from: tuple[int, ...] = ()
        self._held: contextlib.ExitStack | None = None
        self._wait_set: Any = None
        self._empty()

    def _empty(self) -> None:
        """No wait set built: nothing to add, nothing hot."""
        self._sub_handles: tuple = ()
        self._timer_handles: tuple = ()
        self._client_handles: tuple = ()
        self._service_handles: tuple = ()
        self._guard_handles: tuple = ()
        # (index in the wait set, subscription, handle, msg_type, raw, message-only callback)
        self._hot_subs: tuple = ()
        # (index in the wait set, timer, handle)
        self._hot_timers: tuple = ()
        self._cold_sub_indices: tuple[int, ...] = ()
        self._cold_timer_indices: tuple[int, ...] = ()
        self._guard_pointer = -1
        self._node_guards: dict[int, object] = {}

    def _signature(self) -> tuple[int, ...]:
        """Identity of every entity the wait set holds (changes when one is added or removed)."""
        return tuple(
            id(entity)
            for node in self.get_nodes()
            for entities in (
                node.subscriptions,
                hot_subscriptions(node),
                node.timers,
                node.clients,
                node.services,
                node.guards,
            )
            for entity in entities
        )

    def _release(self) -> None:
        """Let go of the wait set and of the entered handles (their destruction may proceed)."""
        held, self._held = self._held, None
        wait_set, self._wait_set = self._wait_set, None
        self._empty()
        self._dirty = True
        if wait_set is not None:
            wait_set.destroy_when_not_in_use()
        if held is not None:
            held.close()

    def _rebuild(self) -> None:
        """Gather the entities of every node, enter their handles, build the wait set."""
        self._release()
        self._dirty = False
        self.rebuilds += 1
        self._built_from = self._signature()
        held = contextlib.ExitStack()
        self._held = held

        def enter(entities: Iterable[Any]) -> list[Any]:
            entered = []
            for entity in entities:
                try:
                    held.enter_context(entity.handle)
                except InvalidHandle:  # destroyed meanwhile
                    continue
                entered.append(entity)
            return entered

        subs, timers, clients, services, guards = [], [], [], [], []
        for node in self.get_nodes():
            subs += enter(node.subscriptions)
            subs += enter(hot_subscriptions(node))  # the node's hot path: served here
            timers += enter(node.timers)
            clients += enter(node.clients)
            services += enter(node.services)
            guards += enter(node.guards)
        own_guards = enter([g for g in (self._guard, self._sigint_gc) if g is not None])
        held.enter_context(self._context.handle)
        all_guards = guards + own_guards
        self._wait_set = _rclpy.WaitSet(
            len(subs),
            len(all_guards),
            len(timers),
            len(clients),
            len(services),
            0,  # events: the QoS-event waitables are served by the ordinary machinery
            self._context.handle,
        )
        self._sub_handles = tuple(s.handle for s in subs)
        self._timer_handles = tuple(t.handle for t in timers)
        self._client_handles = tuple(c.handle for c in clients)
        self._service_handles = tuple(s.handle for s in services)
        self._guard_handles = tuple(g.handle for g in all_guards)
        message_only = Subscription.CallbackType.MessageOnly
        self._hot_subs = tuple(
            (i, s, s.handle, s.msg_type, s.raw, s._callback_type is message_only)
            for i, s in enumerate(subs)
            if _is_plain(s.callback)
        )
        self._cold_sub_indices = tuple(i for i, s in enumerate(subs) if not _is_plain(s.callback))
        self._hot_timers = tuple(
            (i, t, t.handle) for i, t in enumerate(timers) if _is_plain(t.callback)
        )
        self._cold_timer_indices = tuple(
            i for i, t in enumerate(timers) if not _is_plain(t.callback)
        )
        self._guard_pointer = self._guard.handle.pointer if self._guard is not None else -1
        self._node_guards = {g.handle.pointer: g for g in guards}
