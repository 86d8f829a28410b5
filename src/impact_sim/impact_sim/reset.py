"""The state a run or a reset starts from, checked before the simulator takes it (Sec. 5.2).

A start state is θ [rad] inside the joint limits with the tip outside the wall (or touching it)
and θ̇ [rad/s] within the joint speed limits, either given or the paper's net motion only:
θ̇ = J_H⁺ v u, the tip moving at v [m/s] along u = −n with no null motion (eq. 30, J_H⁺ the
inertia-weighted g-inverse of eq. 6). A reset may also move the wall
(:func:`moved_wall`). Every check raises ValueError with the reason; nothing here changes a
state. No ROS import here (a request's point and normal are read by their x, y, z).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from impact_dynamics import ArmModel, operational_inertia

from .contact import Wall


class Vector3Like(Protocol):
    """geometry_msgs Point or Vector3 (anything with float x, y, z)."""

    x: float
    y: float
    z: float


def moved_wall(wall: Wall, point: Vector3Like, normal: Vector3Like) -> Wall:
    """``wall`` moved through ``point`` [m] with outward ``normal`` (a reset's ``move_wall``).

    A planar wall (2-D normal) keeps to the arm's plane: the normal's z must be 0 and the z of
    the point is ignored; a spatial wall may become any plane.

    Raises:
        ValueError: non-finite values, a normal out of the arm's plane, or what
            :class:`Wall` refuses (a zero normal, a point beyond ±1e6 m).
    """
    values = [point.x, point.y, point.z, normal.x, normal.y, normal.z]
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"wall point and normal must be finite, got {values}")
    if len(wall.normal) == 3:  # a spatial arm: any plane
        return wall.moved(tuple(values[:3]), tuple(values[3:]))
    if abs(normal.z) > 1e-9 * max(1.0, math.hypot(normal.x, normal.y)):
        raise ValueError(f"wall normal must lie in the arm's plane (z = {normal.z})")
    return wall.moved((point.x, point.y), (normal.x, normal.y))


def net_motion_velocity(arm: ArmModel, q: np.ndarray, speed: float, wall: Wall) -> np.ndarray:
    """θ̇ = J_H⁺ (v u) [rad/s]: tip speed v [m/s] along u = −n with net motion only (Sec. 5.2).

    Raises:
        SingularConfigurationError: J H⁻¹ Jᵀ is singular at q.
    """
    kin = arm.kinematics(q)
    op = operational_inertia(kin.J, kin.H_inv)
    u = -np.asarray(wall.normal)
    return op.J_H_pinv @ (speed * u)


#: Fastest accepted approach of the tip at a reset [m/s]: far beyond any impact, and small
#: enough that the net-only joint rates J_H⁺ v u cannot overflow (they are then checked
#: against the joint speed limits).
MAX_APPROACH_SPEED = 100.0


def validate_reset(
    arm: ArmModel,
    wall: Wall,
    q: np.ndarray,
    dq: np.ndarray | None,
    approach_speed: float,
    *,
    contact_tolerance: float = 1e-9,
    speed_limits: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Check a reset request and return (θ [rad], θ̇ [rad/s]).

    Args:
        q: joint angles [rad], inside the URDF limits.
        dq: joint rates [rad/s], or None to start with net motion only at ``approach_speed``.
        approach_speed: tip speed along −n [m/s], ≥ 0 (used when ``dq`` is None).
        contact_tolerance: penetration [m] still accepted as "touching".
        speed_limits: largest |θ̇| of each joint [rad/s] (given or from ``approach_speed``);
            None: no limit.

    Raises:
        ValueError: non-finite or wrong-size values, joints outside limits, negative speed,
            joint rates above ``speed_limits``, the tip already inside the wall, or a singular
            configuration with an approach speed.
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (arm.n,):
        raise ValueError(f"position needs {arm.n} values, got {q.size}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"position must be finite, got {q.tolist()}")
    if not arm.within_limits(q):
        raise ValueError(
            f"position {q.tolist()} rad is outside the joint limits "
            f"[{arm.lower_limits.tolist()}, {arm.upper_limits.tolist()}]"
        )
    x = wall.penetration(arm.tip_position(q))
    if x > contact_tolerance:
        raise ValueError(f"the tip would start {x:.6g} m inside the wall")
    given = dq is not None
    if dq is None:
        if not 0.0 <= approach_speed <= MAX_APPROACH_SPEED:  # also NaN
            raise ValueError(
                f"approach_speed must be in [0, {MAX_APPROACH_SPEED:g}] m/s, got {approach_speed!r}"
            )
        try:
            dq = net_motion_velocity(arm, q, approach_speed, wall)
        except ValueError as exc:  # SingularConfigurationError is a ValueError
            raise ValueError(f"cannot give the tip an approach velocity here: {exc}") from exc
    else:
        dq = np.asarray(dq, dtype=float)
        if dq.shape != (arm.n,):
            raise ValueError(f"velocity needs {arm.n} values (or none), got {dq.size}")
        if not np.all(np.isfinite(dq)):
            raise ValueError(f"velocity must be finite, got {dq.tolist()}")
    if speed_limits is not None and not np.all(np.abs(dq) <= speed_limits):
        source = "velocity" if given else f"the net-only rates of approach_speed {approach_speed!r}"
        raise ValueError(
            f"{source}: joint rates {np.asarray(dq).tolist()} rad/s exceed the speed limits "
            f"{np.asarray(speed_limits).tolist()} rad/s (max_joint_speed)"
        )
    return q.copy(), np.array(dq, dtype=float)
