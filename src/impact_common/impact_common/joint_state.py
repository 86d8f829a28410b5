"""Checked conversion of sensor_msgs/JointState into arrays in the arm's joint order."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from sensor_msgs.msg import JointState


class InvalidMessage(ValueError):
    """A message that must be dropped; the text says why."""


class JointStateReader:
    """Reads fields of JointState messages in a fixed joint order.

    Reordered names are mapped; unknown, missing or duplicated names, wrong lengths,
    non-finite values and values outside the field's bounds raise :class:`InvalidMessage`. A
    message without names must list the joints in the reader's order.

    Args:
        joint_names: the arm's joints, in model order.
        bounds: field name → (lowest, highest) value of each joint, in model order (e.g. the
            URDF's position limits, ± the speed limits); fields without bounds only need to be
            finite.
    """

    def __init__(
        self,
        joint_names: Sequence[str],
        *,
        bounds: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
    ) -> None:
        self.joint_names = tuple(joint_names)
        self.n = len(self.joint_names)
        self._index_cache: dict[tuple[str, ...], np.ndarray | None] = {self.joint_names: None}
        self.bounds: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for field, (low, high) in (bounds or {}).items():
            lo, hi = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
            if lo.shape != (self.n,) or hi.shape != (self.n,) or np.any(lo > hi):
                raise ValueError(f"bounds of {field} must be {self.n} pairs low <= high")
            self.bounds[field] = (lo, hi)

    def check_bounds(self, field: str, values: np.ndarray) -> None:
        """Raise :class:`InvalidMessage` naming the first joint of ``values`` (model order)
        outside the bounds of ``field``."""
        limits = self.bounds.get(field)
        if limits is None:
            return
        lo, hi = limits
        outside = np.nonzero((values < lo) | (values > hi))[0]
        if outside.size:
            i = int(outside[0])
            raise InvalidMessage(
                f"{field} of {self.joint_names[i]} = {float(values[i])!r} is outside "
                f"[{lo[i]:g}, {hi[i]:g}]"
            )

    def _order(self, names: Sequence[str]) -> np.ndarray | None:
        key = tuple(names)
        try:
            return self._index_cache[key]
        except KeyError:
            pass
        if len(key) != self.n or set(key) != set(self.joint_names):
            unknown = sorted(set(key) - set(self.joint_names))
            missing = sorted(set(self.joint_names) - set(key))
            raise InvalidMessage(
                f"joint names {list(key)} do not match {list(self.joint_names)}"
                + (f" (unknown {unknown})" if unknown else "")
                + (f" (missing {missing})" if missing else "")
            )
        order = np.array([key.index(name) for name in self.joint_names])
        if len(self._index_cache) < 64:
            self._index_cache[key] = order
        return order

    def read(self, msg: JointState, field: str, *, allow_empty: bool = False) -> np.ndarray | None:
        """One field ('position', 'velocity' or 'effort') as an n-vector in model order.

        Returns:
            the values, or None when the field is empty and ``allow_empty``.

        Raises:
            InvalidMessage: names, length or values are wrong.
        """
        values = getattr(msg, field)
        if len(values) == 0 and allow_empty:
            return None
        if len(values) != self.n:
            raise InvalidMessage(f"{field} has {len(values)} values, expected {self.n}")
        array = np.array(values, dtype=float)
        if not all(math.isfinite(v) for v in array):
            raise InvalidMessage(f"{field} has non-finite values: {array.tolist()}")
        if msg.name:
            order = self._order(msg.name)
            if order is not None:
                array = array[order]
        self.check_bounds(field, array)
        return array
