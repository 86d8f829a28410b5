"""The torque the controller sends for one control period, gravity compensation included: one
function for the controller's law and for the sampled models that predict it.

With the gravity torque G(θ_k) of the sample (zero without gravity) and the limits L [N m]:

- gate open: the scaled damping τ̃_Dp + τ̃_Dh (eqs. 18–20) saturated net-first
  (:func:`.saturation.saturate_net_first`) within what the limits leave beside |G|,
  max(L − |G|, 1e-9 L), then τ = clip(τ_damping + G, ±L);
- gate closed: τ = clip(G, ±L), the compensation alone: the controller sends it whatever its
  gate says, so the arm does not fall while it waits for the wall.

Without limits (``limits`` None) nothing is clipped. Plain Python floats (this runs at 1 kHz).
"""

from __future__ import annotations

from collections.abc import Sequence

from .saturation import SaturatedTorque, saturate_net_first


def damping_limits(limits: Sequence[float], gravity: Sequence[float] | None) -> tuple[float, ...]:
    """What the limits [N m] leave for the damping beside the gravity torque [N m]."""
    if gravity is None:
        return tuple(limits)
    return tuple(max(lim - abs(g), 1e-9 * lim) for lim, g in zip(limits, gravity, strict=True))


def held_command(
    net: Sequence[float],
    null: Sequence[float],
    limits: Sequence[float] | None,
    gravity: Sequence[float] | None = None,
) -> tuple[SaturatedTorque | None, tuple[float, ...]]:
    """The open gate's command: the damping saturated net-first beside G, plus G [N m].

    Args:
        net, null: the scaled net and null damping torques (eqs. 18–19) [N m].
        limits: per-joint limits L > 0 [N m], or None (no saturation).
        gravity: G(θ) [N m], or None (no gravity).

    Returns:
        the saturation (None without limits) and the command.
    """
    if limits is None:
        if gravity is None:
            return None, tuple(p + h for p, h in zip(net, null, strict=True))
        return None, tuple(p + h + g for p, h, g in zip(net, null, gravity, strict=True))
    sat = saturate_net_first(net, null, damping_limits(limits, gravity))
    if gravity is None:
        return sat, sat.command
    return sat, tuple(
        min(lim, max(-lim, c + g)) for c, g, lim in zip(sat.command, gravity, limits, strict=True)
    )


def closed_gate_command(
    n: int, limits: Sequence[float] | None, gravity: Sequence[float] | None = None
) -> tuple[float, ...]:
    """The closed gate's command [N m]: the gravity compensation alone, within the limits
    (zeros for n joints without gravity)."""
    if gravity is None:
        return (0.0,) * n
    if limits is None:
        return tuple(float(g) for g in gravity)
    return tuple(min(lim, max(-lim, g)) for g, lim in zip(gravity, limits, strict=True))
