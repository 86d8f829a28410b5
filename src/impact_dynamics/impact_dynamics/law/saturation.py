"""Actuator saturation that spends the torque budget on the net damping first (paper Section 3.4).

The scaled damping torque is τ̃_D = τ̃_Dp + τ̃_Dh (eq. 20). When some |τ̃_D,i| exceeds its limit
L_i, the paper's argument (the null part does nothing against penetration) says to give up null
torque before net torque. :func:`saturate_net_first` applies

    τ = α τ̃_Dp + β τ̃_Dh,   |τ_i| ≤ L_i,

choosing the largest β ∈ [0, 1] with α = 1; only when even β = 0 leaves the net part above a
limit is the net part scaled down uniformly (α < 1, its direction kept). Plain Python floats:
for n = 3 this is several times faster than numpy, and it runs in the 1 kHz loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from operator import le
from typing import NamedTuple

#: Relative tolerance for "the joint sits on its limit".
LIMIT_TOLERANCE = 1e-9


class SaturatedTorque(NamedTuple):
    """Result of :func:`saturate_net_first` (torques in [N m]); a named tuple, cheap to build.

    Attributes:
        net: α τ̃_Dp, the net part actually applied.
        null: β τ̃_Dh, the null part actually applied.
        command: net + null, each |command_i| ≤ limit_i.
        net_scale: α ∈ [0, 1].
        null_scale: β ∈ [0, 1].
        clamped: per joint, True when its torque ended on its limit because of saturation.
        saturated: α < 1 or β < 1.
    """

    net: tuple[float, ...]
    null: tuple[float, ...]
    command: tuple[float, ...]
    net_scale: float
    null_scale: float
    clamped: tuple[bool, ...]
    saturated: bool


def saturate_net_first(
    net: Sequence[float], null: Sequence[float], limits: Sequence[float]
) -> SaturatedTorque:
    """Limit net + null to ``limits``, scaling the null part down before the net part.

    Args:
        net: scaled net damping torque τ̃_Dp (eq. 18) [N m].
        null: scaled null damping torque τ̃_Dh (eq. 19) [N m].
        limits: per-joint torque limits L_i > 0 [N m].

    Returns:
        the applied parts and scales; see :class:`SaturatedTorque`.

    Raises:
        ValueError: lengths differ, a value is non-finite or a limit is not > 0.
    """
    n = len(limits)
    if len(net) != n or len(null) != n:
        raise ValueError(f"net ({len(net)}), null ({len(null)}) and limits ({n}) lengths differ")
    # A sum is finite when every term is (the per-value loops run only when it is not, to tell
    # an overflowing sum of finite values from a bad value): this runs at 1 kHz.
    if not math.isfinite(sum(net) + sum(null)):
        for value in (*net, *null):
            if not math.isfinite(value):
                raise ValueError(f"torques must be finite, got net={list(net)} null={list(null)}")
    if not (math.isfinite(sum(limits)) and min(limits, default=1.0) > 0.0):
        for limit in limits:
            if not (limit > 0.0 and math.isfinite(limit)):
                raise ValueError(f"torque limits must be finite and > 0, got {list(limits)}")

    # Common case: net and net + null both within the limits, nothing to scale.
    total = [p + h for p, h in zip(net, null, strict=True)]
    if all(map(le, map(abs, net), limits)) and all(map(le, map(abs, total), limits)):
        return SaturatedTorque(
            tuple(map(float, net)),
            tuple(map(float, null)),
            tuple(total),
            1.0,
            1.0,
            (False,) * n,
            False,
        )
    alpha = 1.0
    for p, limit in zip(net, limits, strict=True):
        if abs(p) > limit:
            alpha = min(alpha, limit / abs(p))
    if alpha < 1.0:
        beta = 0.0
    else:
        beta = 1.0
        for p, h, limit in zip(net, null, limits, strict=True):
            # largest β with |p + β h| ≤ L; |p| ≤ L so both bounds are ≥ 0
            if h > 0.0 and p + h > limit:
                beta = min(beta, (limit - p) / h)
            elif h < 0.0 and p + h < -limit:
                beta = min(beta, (limit + p) / -h)
    net_out = tuple(alpha * p for p in net)
    null_out = tuple(beta * h for h in null)
    command = []
    clamped = []
    for p, h, limit in zip(net_out, null_out, limits, strict=True):
        # rounding can leave |p + h| a hair above L: clip, which changes nothing else
        tau = min(limit, max(-limit, p + h))
        command.append(tau)
        clamped.append(beta < 1.0 and abs(tau) >= limit * (1.0 - LIMIT_TOLERANCE))
    saturated = alpha < 1.0 or beta < 1.0
    return SaturatedTorque(
        net=net_out,
        null=null_out,
        command=tuple(command),
        net_scale=alpha,
        null_scale=beta,
        clamped=tuple(clamped),
        saturated=saturated,
    )
