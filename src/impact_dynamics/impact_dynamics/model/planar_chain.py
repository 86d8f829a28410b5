"""The planar closed forms: a planar serial chain of revolute z joints, and its 3R special case.

:class:`PlanarChain` holds one planar chain's parameters (read from the Pinocchio model,
:meth:`PlanarChain.from_arm`) and every closed form the suite uses on it:

- H(θ) (eq. 1), the tip Jacobian J(θ) and the tip of many configurations in one numpy pass
  (:meth:`PlanarChain.kinematics_batch`, any n);
- for three joints (n = 3, d = 2: the paper's arm) the tip and a wall-normal Jacobian row on
  plain floats (:meth:`PlanarChain.tip_3r`, :meth:`PlanarChain.tip_and_projected_jacobian_3r`:
  the simulator's RK4 stages, bench/README.md "Why the simulator's RK4 runs on floats") and
  the inverse kinematics by the redundancy angle (:meth:`PlanarChain.inverse`,
  :meth:`PlanarChain.inverse_batch`, :meth:`PlanarChain.link_angle_range`: the planner's
  closed-form self-motion).

With absolute angles αᵢ = θ₁ + … + θᵢ the tip of a 3R chain with lengths l₁, l₂, l₃ (joint 3 to
the tip) is p = l₁ e(α₁) + l₂ e(α₂) + l₃ e(φ), e(α) = (cos α, sin α), φ = α₃ (eq. 3, planar).
For a contact point p the self-motion is one-dimensional: choose the last link's absolute angle
φ [rad] (the paper varies "the angle between the wall and the third link") and an elbow branch
(the sign of θ₂); the wrist w = p − l₃ e(φ) is then reached by the 2R sub-chain in closed form.

Pinocchio (:class:`.arm.ArmModel`) stays the reference: the tests check every closed form here
against its ``crba``, frame Jacobian and forward kinematics. Immutable and thread-safe.
:func:`planar_chain_mismatch` says, without raising, why an arm is not such a chain, and
:func:`planar_3r` gives the 3R closed forms of an arm that is one (d = 2, n = 3) or None: the
predicate of the planner's and the simulator's fast paths, never a caught exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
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


def planar_chain_mismatch(arm: ArmModel) -> str | None:
    """Why ``arm`` is not a planar chain of revolute z joints in the world x–y plane (task
    axes x, y; joints offset along their parent's x axis, the first at the origin; the tip on
    the last body's x axis), or None when it is one."""
    model = arm.model
    if tuple(arm.task_axes) != (0, 1):
        return "the planar chain needs task axes (x, y)"
    for i in range(1, model.njoints):
        if model.joints[i].shortname() != "JointModelRZ":
            return f"joint {model.names[i]} is not a revolute joint about z"
        placement = model.jointPlacements[i]
        if not np.allclose(placement.rotation, np.eye(3), atol=1e-12):
            return f"joint {model.names[i]} has a rotated placement"
        t = np.asarray(placement.translation)
        if abs(t[1]) > 1e-12 or abs(t[2]) > 1e-12:
            return f"joint {model.names[i]} is not offset along its parent's x"
        if i == 1 and np.linalg.norm(t) > 1e-12:
            return "the first joint must sit at the world origin"
    frame = model.frames[arm.tip_frame_id]
    if frame.parentJoint != model.njoints - 1:
        return "the tip frame must be attached to the last joint"
    tip = np.asarray(frame.placement.translation)
    if abs(tip[1]) > 1e-12 or abs(tip[2]) > 1e-12:
        return "the tip must lie on the last body's x axis"
    return None


def planar_3r(arm: ArmModel) -> PlanarChain | None:
    """The closed forms of ``arm`` when it is a planar chain of three revolute z joints (n = 3
    for a task of d = 2: the paper's arm), else None."""
    if arm.n != 3 or planar_chain_mismatch(arm) is not None:
        return None
    return PlanarChain.from_arm(arm)


@dataclass(frozen=True)
class PlanarChain:
    """A planar serial chain of revolute z joints and its closed forms (see the module).

    Body i (joint i's child) has mass mᵢ [kg], centre of mass at (cxᵢ, cyᵢ) [m] in its joint
    frame, and inertia izzᵢ [kg m²] about its centre of mass. Joint i+1 sits ``link_lengths[i]``
    [m] along body i's x axis; the tip ``tip_length`` [m] along the last body's x axis. With
    absolute angles αᵢ, point x on body i has Jacobian columns z × (x − pⱼ) for joints j ≤ i,
    and H = Σᵢ mᵢ J_{c,i}ᵀ J_{c,i} + izzᵢ J_{ω,i}ᵀ J_{ω,i} (eq. 1).

    Attributes:
        lengths: every link length, the tip's last (l₁, …, lₙ) [m] (derived).
    """

    link_lengths: tuple[float, ...]
    tip_length: float
    masses: tuple[float, ...]
    com: tuple[tuple[float, float], ...]
    izz: tuple[float, ...]
    lengths: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "lengths", (*self.link_lengths, self.tip_length))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.masses)

    @classmethod
    def from_arm(cls, arm: ArmModel) -> PlanarChain:
        """Read the chain's parameters from a Pinocchio arm (bodies merged over fixed joints).

        Raises:
            ValueError: the arm is not such a chain (:func:`planar_chain_mismatch` says why).
        """
        mismatch = planar_chain_mismatch(arm)
        if mismatch is not None:
            raise ValueError(mismatch)
        model = arm.model
        lengths = [float(model.jointPlacements[i].translation[0]) for i in range(2, model.njoints)]
        inertias = [model.inertias[i] for i in range(1, model.njoints)]
        return cls(
            tuple(lengths),
            float(model.frames[arm.tip_frame_id].placement.translation[0]),
            tuple(float(b.mass) for b in inertias),
            tuple((float(b.lever[0]), float(b.lever[1])) for b in inertias),
            tuple(float(b.inertia[2, 2]) for b in inertias),
        )

    @classmethod
    def from_lengths(cls, lengths: tuple[float, ...] = PAPER_LINK_LENGTHS) -> PlanarChain:
        """A massless chain of link lengths l₁, …, lₙ [m] (the last to the tip): its
        kinematics only (H is zero)."""
        n = len(lengths)
        zeros = (0.0,) * n
        return cls(tuple(lengths[:-1]), float(lengths[-1]), zeros, ((0.0, 0.0),) * n, zeros)

    # --- any n, batched ------------------------------------------------------------------
    def kinematics_batch(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """H [kg m²] (N×n×n), J [m/rad] (N×2×n) and tip position [m] (N×2) for q (N×n) [rad]."""
        q = np.asarray(q, dtype=float)
        n = self.n
        if q.ndim != 2 or q.shape[1] != n:
            raise ValueError(f"q must have shape (N, {n}), got {q.shape}")
        alpha = np.cumsum(q, axis=1)
        c, s = np.cos(alpha), np.sin(alpha)
        joints = np.zeros((q.shape[0], n, 2))
        for i, length in enumerate(self.link_lengths):
            joints[:, i + 1, 0] = joints[:, i, 0] + length * c[:, i]
            joints[:, i + 1, 1] = joints[:, i, 1] + length * s[:, i]
        tip = joints[:, -1, :] + self.tip_length * np.stack((c[:, -1], s[:, -1]), axis=1)
        H = np.zeros((q.shape[0], n, n))
        for i in range(n):
            cx, cy = self.com[i]
            point = joints[:, i, :] + np.stack(
                (cx * c[:, i] - cy * s[:, i], cx * s[:, i] + cy * c[:, i]), axis=1
            )
            Jc = _point_jacobian(point, joints[:, : i + 1, :])  # N×2×(i+1)
            H[:, : i + 1, : i + 1] += self.masses[i] * np.einsum("nki,nkj->nij", Jc, Jc)
            H[:, : i + 1, : i + 1] += self.izz[i]
        J = _point_jacobian(tip, joints)
        return H, J, tip

    # --- three joints, on floats -----------------------------------------------------------
    def tip_3r(self, q1: float, q2: float, q3: float) -> tuple[float, float]:
        """Tip position (x, y) [m] of a 3R chain at joint angles θ [rad]."""
        l1, l2, l3 = self.lengths
        a2 = q1 + q2
        a3 = a2 + q3
        return (
            l1 * math.cos(q1) + l2 * math.cos(a2) + l3 * math.cos(a3),
            l1 * math.sin(q1) + l2 * math.sin(a2) + l3 * math.sin(a3),
        )

    def tip_and_projected_jacobian_3r(
        self, q1: float, q2: float, q3: float, n_x: float, n_y: float
    ) -> tuple[float, float, float, float, float]:
        """Tip (x, y) [m] of a 3R chain and the row nᵀ J = (j₁, j₂, j₃) [m/rad] for the
        direction n: column i of J is z × (p − pᵢ), so jᵢ = n_y (p − pᵢ)_x − n_x (p − pᵢ)_y.

        Returns:
            (x, y, j₁, j₂, j₃): nᵀ ṗ = j₁ θ̇₁ + j₂ θ̇₂ + j₃ θ̇₃, and the torque of a tip force
            f n is f (j₁, j₂, j₃) [N m] (Jᵀ F, eq. 21).
        """
        l1, l2, l3 = self.lengths
        a2 = q1 + q2
        a3 = a2 + q3
        # link vectors, tip-side first: r3 = p − p₃, r2 = p − p₂, r1 = p − p₁ = p
        r3x, r3y = l3 * math.cos(a3), l3 * math.sin(a3)
        r2x, r2y = r3x + l2 * math.cos(a2), r3y + l2 * math.sin(a2)
        r1x, r1y = r2x + l1 * math.cos(q1), r2y + l1 * math.sin(q1)
        return (r1x, r1y, n_y * r1x - n_x * r1y, n_y * r2x - n_x * r2y, n_y * r3x - n_x * r3y)

    # --- three joints: the inverse kinematics by the redundancy angle ----------------------
    def _lengths_3r(self) -> tuple[float, ...]:
        if self.n != 3:
            raise ValueError(f"the 3R inverse kinematics needs 3 joints, the chain has {self.n}")
        return self.lengths

    def reach(self) -> tuple[float, float]:
        """(r_min, r_max) [m]: the annulus of wrist distances the 2R sub-chain of a 3R reaches."""
        l1, l2, _ = self._lengths_3r()
        return abs(l1 - l2), l1 + l2

    def inverse(self, point: np.ndarray, link_angle: float, branch: int) -> np.ndarray:
        """Joint angles [rad] of a 3R with the tip on ``point`` and θ₁+θ₂+θ₃ = ``link_angle``.

        Args:
            point: contact point (x, y) [m].
            link_angle: absolute angle φ of the last link [rad].
            branch: +1 for θ₂ ≥ 0, −1 for θ₂ ≤ 0 (elbow down / up for a point on the +x side).

        Returns:
            q with θ₁, θ₃ wrapped to (−π, π] and θ₂ in [−π, π].

        Raises:
            UnreachableError: the wrist is outside the 2R annulus.
            ValueError: bad branch, non-finite inputs, or not three joints.
        """
        if branch not in (1, -1):
            raise ValueError(f"branch must be +1 or -1, got {branch!r}")
        p = np.asarray(point, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)) or not math.isfinite(link_angle):
            raise ValueError("point must be 2 finite numbers and link_angle finite")
        l1, l2, l3 = self._lengths_3r()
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
        l1, l2, l3 = self._lengths_3r()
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
        """Intervals of φ [rad] (unwrapped, about the point's bearing) where a 3R reaches
        ``point``.

        The wrist w(φ) = p − l₃ e(φ) lies on a circle about p; it must stay in the annulus
        r_min ≤ |w| ≤ r_max. |w|² = |p|² + l₃² − 2 l₃ |p| cos(φ − ψ), ψ = atan2(p).

        Raises:
            UnreachableError: no φ reaches the point.
        """
        p = np.asarray(point, dtype=float)
        rho = float(np.hypot(p[0], p[1]))
        l3 = self._lengths_3r()[2]
        r_min, r_max = self.reach()
        psi = math.atan2(p[1], p[0])
        base = rho * rho + l3 * l3
        if rho < 1e-12:
            if not r_min <= l3 <= r_max:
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
        if d_min == 0.0:
            return [(psi - d_max, psi + d_max)]
        return [(psi + d_min, psi + d_max), (psi - d_max, psi - d_min)]


def _point_jacobian(point: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Columns z × (point − pⱼ): N×2×k for point N×2 and joint positions N×k×2 [m/rad]."""
    d = point[:, None, :] - joints
    return np.stack((-d[:, :, 1], d[:, :, 0]), axis=1)


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle, or elementwise an array of angles, to (−π, π] [rad]; a float for a float."""
    wrapped = np.remainder(np.asarray(angle, dtype=float) + math.pi, _TWO_PI) - math.pi
    wrapped = np.where(wrapped <= -math.pi, math.pi, wrapped)
    return float(wrapped) if wrapped.ndim == 0 else wrapped
