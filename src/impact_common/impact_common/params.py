"""Declarative parameter tables: one table per node, validated at start and on every change.

generate_parameter_library is not on PyPI, so each node lists its parameters as
:class:`ParamSpec` rows; :func:`declare_parameters` declares them with descriptors, checks the
start values (raising :class:`ParameterConfigError` with every problem found, so ``main`` can exit
non-zero with a clear message), and installs an on-set callback that refuses invalid run-time
changes with a reason and keeps the old value.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

#: A check returns None when the value is acceptable, else the reason it is not.
Check = Callable[[Any], "str | None"]


class ParameterConfigError(ValueError):
    """The node's start parameters are invalid; the message lists each problem."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a node.

    Attributes:
        name: parameter name.
        default: default value; its type is the parameter's type (float, int, bool, str, or a
            list of floats/strings).
        description: what it is, with units.
        read_only: True when it cannot change after start.
        checks: validators run at start and on each change.
    """

    name: str
    default: Any
    description: str
    read_only: bool = True
    checks: tuple[Check, ...] = ()

    def validate(self, value: Any) -> str | None:
        """The first reason ``value`` is refused, or None."""
        for check in self.checks:
            try:
                reason = check(value)
            except (TypeError, ValueError) as exc:
                reason = f"invalid value {value!r} ({exc})"
            if reason:
                return f"{self.name}: {reason}"
        return None


# --- checks --------------------------------------------------------------------------------
def _as_list(value: Any) -> list:
    return list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else [value]


def finite(value: Any) -> str | None:
    """All numbers finite."""
    bad = [v for v in _as_list(value) if not math.isfinite(float(v))]
    return f"must be finite, got {value!r}" if bad else None


def non_negative(value: Any) -> str | None:
    """All numbers finite and ≥ 0."""
    return finite(value) or (
        f"must be >= 0, got {value!r}" if any(float(v) < 0 for v in _as_list(value)) else None
    )


def positive(value: Any) -> str | None:
    """All numbers finite and > 0."""
    return finite(value) or (
        f"must be > 0, got {value!r}" if any(float(v) <= 0 for v in _as_list(value)) else None
    )


def length(n: int) -> Check:
    """Exactly ``n`` entries."""

    def check(value: Any) -> str | None:
        got = len(_as_list(value))
        return None if got == n else f"must have {n} values, got {got}"

    return check


def one_of(*choices: str) -> Check:
    """One of the given strings."""

    def check(value: Any) -> str | None:
        return None if value in choices else f"must be one of {', '.join(choices)}; got {value!r}"

    return check


def at_most(limit: float) -> Check:
    """All numbers ≤ ``limit``."""

    def check(value: Any) -> str | None:
        if any(float(v) > limit for v in _as_list(value)):
            return f"must be <= {limit}, got {value!r}"
        return None

    return check


# --- declaration ---------------------------------------------------------------------------
def declare_parameters(node: Node, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Declare ``specs`` on ``node``, validate their start values and guard later changes.

    Returns:
        name → start value.

    Raises:
        ParameterConfigError: a start value has the wrong type or fails a check.
    """
    by_name = {spec.name: spec for spec in specs}
    problems: list[str] = []
    values: dict[str, Any] = {}
    for spec in specs:
        descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
        try:
            param = node.declare_parameter(spec.name, spec.default, descriptor)
        except (InvalidParameterTypeException, ParameterException, TypeError) as exc:
            problems.append(
                f"{spec.name}: wrong type ({exc}); expected {type(spec.default).__name__}"
                f" like {spec.default!r}"
            )
            continue
        value = param.value
        reason = spec.validate(value)
        if reason:
            problems.append(reason)
        values[spec.name] = value
    if problems:
        raise ParameterConfigError("invalid parameters: " + "; ".join(problems))

    def on_set(params: list[Parameter]) -> SetParametersResult:
        try:
            return check_all(params)
        except Exception as exc:  # a validator bug must not end the node: refuse the change
            return SetParametersResult(
                successful=False, reason=f"internal error while validating: {exc!r}"
            )

    def check_all(params: list[Parameter]) -> SetParametersResult:
        for param in params:
            spec = by_name.get(param.name)
            if spec is None:
                continue
            if param.type_ == Parameter.Type.NOT_SET:
                return SetParametersResult(successful=False, reason=f"{param.name}: cannot unset")
            reason = spec.validate(param.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values
