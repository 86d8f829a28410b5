"""What the plans of one contact point share: a memo their caller keeps while it plans there.

A study case plans each of its criteria at one point (:mod:`impact_bringup.study.case`). The
mechanisms that search from many starts repeat work there that does not depend on the
criterion: the starts brought onto the point (:func:`.chain_search.on_point`), the traced
curves (:func:`.traced_self_motion.curves`), and for the searched mechanism a_x's screening and
the first Newton steps of its polish, which peak_penetration climbs before its own
(:func:`.null_space.explore_searched`). :class:`PointMemo` keeps each of them once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TypeVar

import numpy as np

_Kept = TypeVar("_Kept")


class PointMemo:
    """The memo of one contact point (see the module), kept by its caller while it plans there.

    Each result is kept under everything it is computed from (the planner, the point, the
    impact direction, the conditions, the number of starts), and computed by the same pure
    functions, so a plan made with a memo is identical to one made without; the kept arrays
    are read-only. One memo per point and thread; not shared between threads.

    Attributes:
        hits: results served from the memo so far.
    """

    def __init__(self) -> None:
        self._kept: dict[tuple[object, ...], tuple[object, object]] = {}
        self.hits = 0

    def kept(self, planner: object, key: tuple[object, ...], make: Callable[[], _Kept]) -> _Kept:
        """The value of ``make()`` for ``key`` of ``planner``, computed on the first call."""
        full = (id(planner), *key)
        if full in self._kept:
            self.hits += 1
            return self._kept[full][1]  # type: ignore[return-value]
        value = make()
        _read_only(value)
        self._kept[full] = (planner, value)  # the planner held: its id is not reused meanwhile
        return value


def _read_only(value: object) -> None:
    """Make every array in ``value`` (an array, a tuple or list of values, a dataclass)
    read-only: a kept result is shared by the plans that take it."""
    if isinstance(value, np.ndarray):
        value.flags.writeable = False
    elif isinstance(value, tuple | list):
        for item in value:
            _read_only(item)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            _read_only(getattr(value, f.name))
