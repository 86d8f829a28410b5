"""Closed-form inverse kinematics of the paper's planar 3R arm, parameterised by redundancy.

The tip of a planar 3R arm with link lengths l₁, l₂ and l₃ (joint 3 to tip) is at

    p = l₁ e(θ₁) + l₂ e(θ₁+θ₂) + l₃ e(φ),   e(α) = (cos α, sin α),   φ = θ₁ + θ₂ + θ₃.

For a contact point p the self-motion is one-dimensional: choose the last link's absolute angle
φ [rad] (the redundancy parameter; the paper varies "the angle between the wall and the third
link") and an elbow branch (sign of θ₂); the wrist w = p − l₃ e(φ) is then reached by the 2R
sub-chain in closed form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .arm import ArmModel

#: Slack on cos θ₂ beyond [−1, 1] still counted as reachable (rounding on the annulus' edges).
REACH_TOLERANCE = 1e-12
_TWO_PI = 2.0 * math.pi

#: Link lengths of the paper's arm, Table 1 [m]: a₁, a₂, and a₃ + end-effector (0.92 + 0.08).
PAPER_LINK_LENGTHS: tuple[float, float, float] = (1.0, 1.0, 1.0)


class UnreachableError(ValueError):
    """No configuration puts the tip on the requested point with the requested last-link angle."""


@dataclass(frozen=True)
class Planar3R:
    """Geometry of a planar 3R arm.

    Attributes:
        lengths: l₁, l₂, l₃ [m], l₃ from joint 3 to the tip.
    """

    lengths: tuple[float, float, float] = PAPER_LINK_LENGTHS

    def forward(self, q: np.ndarray) -> np.ndarray:
        """Tip position (x, y) [m] for joint angles q [rad]."""
        l1, l2, l3 = self.lengths
        a1, a12 = q[0], q[0] + q[1]
        a123 = a12 + q[2]
        return np.array(
            [
                l1 * math.cos(a1) + l2 * math.cos(a12) + l3 * math.cos(a123),
                l1 * math.sin(a1) + l2 * math.sin(a12) + l3 * math.sin(a123),
            ]
        )

    def reach(self) -> tuple[float, float]:
        """(r_min, r_max) [m]: the annulus of wrist distances the 2R sub-chain reaches."""
        l1, l2, _ = self.lengths
        return abs(l1 - l2), l1 + l2

    def inverse(self, point: np.ndarray, link_angle: float, branch: int) -> np.ndarray:
        """Joint angles [rad] with the tip on ``point`` and θ₁+θ₂+θ₃ = ``link_angle``.

        Args:
            point: contact point (x, y) [m].
            link_angle: absolute angle φ of the last link [rad].
            branch: +1 for θ₂ ≥ 0, −1 for θ₂ ≤ 0 (elbow down / up for a point on the +x side).

        Returns:
            q with θ₁, θ₃ wrapped to (−π, π] and θ₂ in [−π, π].

        Raises:
            UnreachableError: the wrist is outside the 2R annulus.
            ValueError: bad branch or non-finite inputs.
        """
        if branch not in (1, -1):
            raise ValueError(f"branch must be +1 or -1, got {branch!r}")
        p = np.asarray(point, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)) or not math.isfinite(link_angle):
            raise ValueError("point must be 2 finite numbers and link_angle finite")
        l1, l2, l3 = self.lengths
        wx = p[0] - l3 * math.cos(link_angle)
        wy = p[1] - l3 * math.sin(link_angle)
        r2 = wx * wx + wy * wy
        c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if c2 > 1.0 + REACH_TOLERANCE or c2 < -1.0 - REACH_TOLERANCE:
            raise UnreachableError(
                f"point ({p[0]:.4g}, {p[1]:.4g}) with last-link angle {link_angle:.4g} rad puts "
                f"the wrist {math.sqrt(r2):.4g} m from the base, outside [{abs(l1 - l2):.4g}, "
                f"{l1 + l2:.4g}] m"
            )
        c2 = min(1.0, max(-1.0, c2))
        q2 = branch * math.acos(c2)
        q1 = math.atan2(wy, wx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        q3 = link_angle - q1 - q2
        return np.array([wrap_angle(q1), q2, wrap_angle(q3)])

    def inverse_batch(
        self, point: np.ndarray, link_angle: np.ndarray, branch: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`inverse` for many last-link angles φ [rad] and branches (±1) at once.

        Args:
            point: contact point (x, y) [m]; link_angle: φ (N) [rad]; branch: ±1 (N).

        Returns:
            q (N×3) [rad], wrapped like :meth:`inverse`, and a mask of the samples whose
            wrist lies in the 2R annulus (the others hold the clamped, nearest configuration).
        """
        l1, l2, l3 = self.lengths
        phi = np.asarray(link_angle, dtype=float)
        sign = np.asarray(branch, dtype=float)
        wx = point[0] - l3 * np.cos(phi)
        wy = point[1] - l3 * np.sin(phi)
        c2 = (wx * wx + wy * wy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        reachable = (c2 <= 1.0 + REACH_TOLERANCE) & (c2 >= -1.0 - REACH_TOLERANCE)
        q2 = sign * np.arccos(np.clip(c2, -1.0, 1.0))
        q1 = np.arctan2(wy, wx) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        q3 = phi - q1 - q2
        return np.stack((wrap_angle(q1), q2, wrap_angle(q3)), axis=1), reachable

    def link_angle_range(self, point: np.ndarray) -> list[tuple[float, float]]:
        """Intervals of φ [rad] (unwrapped, about the point's bearing) where ``point`` is reachable.

        The wrist w(φ) = p − l₃ e(φ) lies on a circle about p; it must stay in the annulus
        r_min ≤ |w| ≤ r_max. |w|² = |p|² + l₃² − 2 l₃ |p| cos(φ − ψ), ψ = atan2(p).

        Raises:
            UnreachableError: no φ reaches the point.
        """
        p = np.asarray(point, dtype=float)
        rho = float(np.hypot(p[0], p[1]))
        _, _, l3 = self.lengths
        r_min, r_max = self.reach()
        psi = math.atan2(p[1], p[0])
        base = rho * rho + l3 * l3
        if rho < 1e-12:
            ok = r_min <= l3 <= r_max
            if not ok:
                raise UnreachableError("the base point is unreachable")
            return [(-math.pi, math.pi)]
        # cos(φ − ψ) in [lo, hi] keeps |w| within [r_min, r_max]
        hi = (base - r_min * r_min) / (2.0 * l3 * rho)
        lo = (base - r_max * r_max) / (2.0 * l3 * rho)
        if lo > 1.0 or hi < -1.0:
            raise UnreachableError(
                f"point ({p[0]:.4g}, {p[1]:.4g}) is {rho:.4g} m from the base: out of reach"
            )
        lo, hi = max(lo, -1.0), min(hi, 1.0)
        d_max = math.acos(lo)  # |φ − ψ| ≤ d_max
        d_min = math.acos(hi)  # |φ − ψ| ≥ d_min
        intervals = [(psi + d_min, psi + d_max), (psi - d_max, psi - d_min)]
        if d_min == 0.0:
            intervals = [(psi - d_max, psi + d_max)]
        return intervals


def planar_3r_from_arm(arm: ArmModel) -> Planar3R:
    """Link lengths of a planar 3R ``arm`` read from its model at θ = 0 [m].

    Raises:
        ValueError: the arm does not have exactly three joints.
    """
    if arm.n != 3:
        raise ValueError(f"a planar 3R arm has 3 joints, this one has {arm.n}")
    q0 = np.zeros(3)
    joints = [np.asarray(p.translation) for p in _joint_placements(arm, q0)]
    tip = arm.tip_position(q0)
    l1 = float(np.linalg.norm(joints[1][:2] - joints[0][:2]))
    l2 = float(np.linalg.norm(joints[2][:2] - joints[1][:2]))
    l3 = float(np.linalg.norm(tip - joints[2][list(arm.task_axes)]))
    return Planar3R((l1, l2, l3))


def _joint_placements(arm: ArmModel, q: np.ndarray) -> list:
    import pinocchio as pin

    pin.forwardKinematics(arm.model, arm.data, q)
    return [arm.data.oMi[i] for i in range(1, arm.model.njoints)]


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle, or elementwise an array of angles, to (−π, π] [rad]; a float for a float."""
    wrapped = np.remainder(np.asarray(angle, dtype=float) + math.pi, _TWO_PI) - math.pi
    wrapped = np.where(wrapped <= -math.pi, math.pi, wrapped)
    return float(wrapped) if wrapped.ndim == 0 else wrapped
