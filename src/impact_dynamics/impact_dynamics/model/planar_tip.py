"""Tip position and wall-normal Jacobian of a planar 3R chain in closed form, on plain floats.

The simulator evaluates the tip at every RK4 stage of every substep to decide whether the wall
pushes; written out for three revolute z joints on Python floats this costs less than the two
Pinocchio calls (``forwardKinematics``, ``updateFramePlacement``) and numpy indexing it replaces
(bench/README.md, "Why the simulator's RK4 runs on floats").
:class:`~impact_dynamics.model.arm.ArmModel` (Pinocchio) remains the reference; the tests check this
module against it.

With absolute link angles α₁ = θ₁, α₂ = θ₁ + θ₂, α₃ = θ₁ + θ₂ + θ₃ and link lengths l₁, l₂, l₃
(l₃ = joint 3 to the tip), the tip is (eq. 3, the planar forward kinematics)

    p = Σᵢ lᵢ (cos αᵢ, sin αᵢ),

and column i of its Jacobian J = ∂p/∂θ is z × (p − pᵢ) with pᵢ the position of joint i, so for
a unit direction n the row nᵀ J [m/rad] has entries

    nᵀ (z × (p − pᵢ)) = n_y (p − pᵢ)_x − n_x (p − pᵢ)_y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .arm import ArmModel
from .planar_chain import PlanarChainDynamics


@dataclass(frozen=True, slots=True)
class PlanarTip3R:
    """Closed-form tip kinematics of a planar chain of three revolute z joints.

    Attributes:
        l1: joint 1 → joint 2 [m].
        l2: joint 2 → joint 3 [m].
        l3: joint 3 → tip [m].
    """

    l1: float
    l2: float
    l3: float

    @classmethod
    def from_arm(cls, arm: ArmModel) -> PlanarTip3R:
        """Read the link lengths of a Pinocchio arm.

        Raises:
            ValueError: the arm is not a planar chain of three revolute z joints (x, y task axes,
                joints offset along their parent's x axis, tip on the last body's x axis).
        """
        chain = PlanarChainDynamics.from_arm(arm)
        if chain.n != 3:
            raise ValueError(f"PlanarTip3R needs 3 joints, the arm has {chain.n}")
        return cls(chain.link_lengths[0], chain.link_lengths[1], chain.tip_length)

    def position(self, q1: float, q2: float, q3: float) -> tuple[float, float]:
        """Tip position (x, y) [m] at joint angles θ [rad]."""
        a2 = q1 + q2
        a3 = a2 + q3
        return (
            self.l1 * math.cos(q1) + self.l2 * math.cos(a2) + self.l3 * math.cos(a3),
            self.l1 * math.sin(q1) + self.l2 * math.sin(a2) + self.l3 * math.sin(a3),
        )

    def position_and_projected_jacobian(
        self, q1: float, q2: float, q3: float, n_x: float, n_y: float
    ) -> tuple[float, float, float, float, float]:
        """Tip (x, y) [m] and the row nᵀ J = (j₁, j₂, j₃) [m/rad] for the direction n.

        Returns:
            (x, y, j₁, j₂, j₃): nᵀ ṗ = j₁ θ̇₁ + j₂ θ̇₂ + j₃ θ̇₃, and the torque of a tip force
            f n is f (j₁, j₂, j₃) [N m] (Jᵀ F, eq. 21).
        """
        a2 = q1 + q2
        a3 = a2 + q3
        # link vectors, tip-side first: r3 = p − p₃, r2 = p − p₂, r1 = p − p₁ = p
        r3x, r3y = self.l3 * math.cos(a3), self.l3 * math.sin(a3)
        r2x, r2y = r3x + self.l2 * math.cos(a2), r3y + self.l2 * math.sin(a2)
        r1x, r1y = r2x + self.l1 * math.cos(q1), r2y + self.l1 * math.sin(q1)
        return (
            r1x,
            r1y,
            n_y * r1x - n_x * r1y,
            n_y * r2x - n_x * r2y,
            n_y * r3x - n_x * r3y,
        )
