"""Declarative parameter tables: one table per node, validated at start and on every change.

generate_parameter_library is not on PyPI, so each node lists its parameters as
:class:`ParamSpec` rows. :func:`declare_parameters` declares them with descriptors generated
from their checks (:func:`descriptor`: the ranges and constraint text that ``ros2 param
describe`` and parameter GUIs show), checks the start values (raising
:class:`ParameterConfigError` with every problem found, so ``main`` can exit non-zero with a
clear message), and installs callbacks that refuse invalid run-time changes with the checks'
reason and keep the old value. The checks decide; the descriptor only describes them.
"""

from __future__ import annotations

import math
import re
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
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


def _number(limit: float) -> str:
    """``limit`` as written in a reason: 0, 16, 1e-06, inf."""
    return str(int(limit)) if float(limit).is_integer() and abs(limit) < 1e15 else f"{limit:g}"


def constraint(text: str) -> Callable[[Check], Check]:
    """Decorate a check with the text :func:`descriptor` puts in ``additional_constraints``."""

    def mark(check: Check) -> Check:
        check.constraint = text  # type: ignore[attr-defined]
        return check

    return mark


@constraint("finite")
def finite(value: Any) -> str | None:
    """All numbers finite."""
    bad = [v for v in _as_list(value) if not math.isfinite(float(v))]
    return f"must be finite, got {value!r}" if bad else None


@dataclass(frozen=True)
class Bound:
    """A check that every number is finite and inside an interval.

    It is also what the generated descriptor says: a scalar parameter gets the closed interval
    as its ``FloatingPointRange`` / ``IntegerRange`` (an open end stays closed there, the text
    in ``additional_constraints`` says it is open, and this check keeps refusing it).

    Attributes:
        lower: smallest allowed value (-inf: none).
        upper: largest allowed value (inf: none).
        lower_open: True when ``lower`` itself is refused.
        upper_open: True when ``upper`` itself is refused.
    """

    lower: float = -math.inf
    upper: float = math.inf
    lower_open: bool = False
    upper_open: bool = False

    def admits(self, v: float) -> bool:
        """True when the number ``v`` lies in the interval."""
        above = v > self.lower if self.lower_open else v >= self.lower
        below = v < self.upper if self.upper_open else v <= self.upper
        return above and below

    @property
    def constraint(self) -> str:
        """The interval in words: '> 0', '>= 0', '<= 100000', 'in [0, 99]'."""
        lo, hi = self.lower, self.upper
        if math.isinf(hi):
            return f"{'>' if self.lower_open else '>='} {_number(lo)}"
        if math.isinf(lo):
            return f"{'<' if self.upper_open else '<='} {_number(hi)}"
        return (
            f"in {'(' if self.lower_open else '['}{_number(lo)}, "
            f"{_number(hi)}{')' if self.upper_open else ']'}"
        )

    def __call__(self, value: Any) -> str | None:
        reason = finite(value)
        if reason or all(self.admits(float(v)) for v in _as_list(value)):
            return reason
        return f"must be {self.constraint}, got {value!r}"


#: All numbers finite and ≥ 0.
non_negative = Bound(lower=0.0)
#: All numbers finite and > 0.
positive = Bound(lower=0.0, lower_open=True)


def at_least(limit: float) -> Bound:
    """All numbers finite and ≥ ``limit``."""
    return Bound(lower=limit)


def greater_than(limit: float) -> Bound:
    """All numbers finite and > ``limit``."""
    return Bound(lower=limit, lower_open=True)


def at_most(limit: float) -> Bound:
    """All numbers finite and ≤ ``limit``."""
    return Bound(upper=limit)


def between(lower: float, upper: float) -> Bound:
    """All numbers finite and in [``lower``, ``upper``]."""
    return Bound(lower=lower, upper=upper)


def length(n: int) -> Check:
    """Exactly ``n`` entries."""

    @constraint(f"exactly {n} values")
    def check(value: Any) -> str | None:
        got = len(_as_list(value))
        return None if got == n else f"must have {n} values, got {got}"

    return check


def one_of(*choices: str) -> Check:
    """One of the given strings."""

    @constraint(f"one of: {', '.join(choices)}")
    def check(value: Any) -> str | None:
        return None if value in choices else f"must be one of {', '.join(choices)}; got {value!r}"

    return check


@constraint("not the zero vector")
def nonzero_vector(value: Any) -> str | None:
    """A vector of norm > 1e-9."""
    return None if math.hypot(*(float(v) for v in value)) > 1e-9 else "must be non-zero"


@constraint("empty, or letters, digits, _ and / not starting with /")
def frame_prefix(value: Any) -> str | None:
    """A tf frame prefix (robot_state_publisher's ``frame_prefix``): tf2 refuses frame names
    that start with ``/``, and names are letters, digits, ``_`` and ``/``."""
    text = str(value)
    if text.startswith("/") or not FRAME_CHARS.fullmatch(text):
        return f"must be letters, digits, _ and / and not start with /; got {value!r}"
    return None


FRAME_CHARS = re.compile(r"[A-Za-z0-9_/]*")


# --- descriptors ---------------------------------------------------------------------------
INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ParameterDescriptor of ``spec``, generated from its checks (what tools show).

    A scalar float or integer parameter with :class:`Bound` checks gets their intersection as
    ``floating_point_range`` / ``integer_range`` (step 0 / 1: any value in it); every check's
    words go into ``additional_constraints`` ("each value" for list parameters), so open ends,
    lengths and choices are visible too. The checks stay what decides; the range is never
    narrower than what they accept.
    """
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    bounds = [c for c in spec.checks if isinstance(c, Bound)]
    words = [getattr(c, "constraint", "") for c in spec.checks]
    if bounds and isinstance(spec.default, float):
        desc.floating_point_range = [
            FloatingPointRange(
                from_value=float(max(b.lower for b in bounds)),
                to_value=float(min(b.upper for b in bounds)),
                step=0.0,
            )
        ]
    elif bounds and _is_int(spec.default):
        lower = max(
            math.floor(b.lower) + 1 if b.lower_open and math.isfinite(b.lower) else b.lower
            for b in bounds
        )
        upper = min(
            math.ceil(b.upper) - 1 if b.upper_open and math.isfinite(b.upper) else b.upper
            for b in bounds
        )
        desc.integer_range = [
            IntegerRange(
                from_value=INT64_MIN if math.isinf(lower) else math.ceil(lower),
                to_value=INT64_MAX if math.isinf(upper) else math.floor(upper),
                step=1,
            )
        ]
    if words:
        elementwise = isinstance(spec.default, (list, tuple))
        desc.additional_constraints = "; ".join(
            f"each value {w}" if elementwise and _per_value(c) else w
            for c, w in zip(spec.checks, words, strict=True)
            if w
        )
    return desc


def _per_value(check: Check) -> bool:
    return isinstance(check, Bound) or check is finite


# --- declaration ---------------------------------------------------------------------------
class _Refused(Parameter):
    """A proposed value the checks refused, standing in the current value's place.

    rclpy applies a descriptor's range before any on-set callback, so a value outside the
    generated range would come back with rclpy's own reason. The pre-set callback therefore
    runs the checks first and swaps a refused value for the current one (which passes the
    range) carrying the checks' reason; the on-set callback then refuses it with that reason.
    """

    def __init__(self, current: Parameter, reason: str) -> None:
        super().__init__(current.name, current.type_, current.value)
        self.reason = reason


def _declare(node: Node, spec: ParamSpec) -> Parameter:
    """Declare ``spec`` with its generated descriptor.

    A start value outside the generated range makes rclpy refuse the declaration with its own
    reason; the parameter is then declared without a range, so the checks give theirs.
    """
    try:
        return node.declare_parameter(spec.name, spec.default, descriptor(spec))
    except InvalidParameterValueException:
        plain = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
        return node.declare_parameter(spec.name, spec.default, plain)


def declare_parameters(node: Node, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` (descriptors from :func:`descriptor`), validate their start
    values and guard later changes.

    Returns:
        name → start value.

    Raises:
        ParameterConfigError: a start value has the wrong type or fails a check.
    """
    # One pair of callbacks per node, however many tables it declares (the robot's first, then
    # its own): rclpy hands every pre-set callback the original list and joins their results,
    # so a second pair would let the unchecked original through to rclpy's range check.
    by_name = _GUARDED.get(node)
    first_table = by_name is None
    if by_name is None:
        by_name = _GUARDED[node] = {}
    by_name.update({spec.name: spec for spec in specs})
    problems: list[str] = []
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            param = _declare(node, spec)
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

    def pre_set(params: list[Parameter]) -> list[Parameter]:
        checked = []
        for param in params:
            spec = by_name.get(param.name)
            if spec is not None and node.has_parameter(param.name):
                current = node.get_parameter(param.name)
                # Wrong types and unsetting are left to rclpy and on_set (their own reasons).
                if param.type_ == current.type_ != Parameter.Type.NOT_SET:
                    reason = spec.validate(param.value)
                    if reason:
                        param = _Refused(current, reason)
            checked.append(param)
        return checked

    def on_set(params: list[Parameter]) -> SetParametersResult:
        try:
            return check_all(params)
        except Exception as exc:  # a validator bug must not end the node: refuse the change
            return SetParametersResult(
                successful=False, reason=f"internal error while validating: {exc!r}"
            )

    def check_all(params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if isinstance(param, _Refused):
                return SetParametersResult(successful=False, reason=param.reason)
            spec = by_name.get(param.name)
            if spec is None:
                continue
            if param.type_ == Parameter.Type.NOT_SET:
                return SetParametersResult(successful=False, reason=f"{param.name}: cannot unset")
            reason = spec.validate(param.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    if first_table:
        node.add_pre_set_parameters_callback(pre_set)
        node.add_on_set_parameters_callback(on_set)
    return values


#: node → the specs its parameter callbacks check (every table declared on it).
_GUARDED: weakref.WeakKeyDictionary[Node, dict[str, ParamSpec]] = weakref.WeakKeyDictionary()
