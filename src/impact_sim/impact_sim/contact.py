"""Contact models of the spring wall (paper Section 3.2: the environment is a spring).

The wall is a line in the arm's plane (2-D point and normal, a planar arm) or a plane in space
(3-D point and normal, a spatial arm such as the Panda's table) through ``point`` with outward
unit normal n (toward the arm). With the tip at p, the penetration is x = (p_wall − p)·n [m],
positive inside the wall, and its rate ẋ = −n·ṗ [m/s] is positive moving into the wall. The
wall pushes the tip with F = f n, f ≥ 0 [N] (unilateral, frictionless):

- ``ideal_spring`` (the paper's wall): f = K_e x for x > 0, else 0;
- ``kelvin_voigt``: f = max(K_e x + D ẋ, 0) for x > 0 (spring and damper, never pulling);
- ``hunt_crossley``: f = max(K_e x (1 + d ẋ), 0) for x > 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from impact_dynamics import paper

CONTACT_MODELS: tuple[str, ...] = ("ideal_spring", "kelvin_voigt", "hunt_crossley")

#: Largest ω·h at which classical RK4 keeps the contact oscillation accurate (amplitude error per
#: step ≈ (ωh)⁶/144 < 1e-4; RK4 is stable up to 2√2 but already loses ~8 % per step at 1.5).
ACCURATE_OMEGA_STEP = 0.5


#: Farthest accepted wall point from the origin [m] per coordinate: any wall the arm could
#: touch is far inside; beyond it sums of coordinates could overflow.
MAX_WALL_COORDINATE = 1e6


def _unit_normal(normal: Sequence[float]) -> tuple[float, ...]:
    n = np.asarray(normal, dtype=float)
    if n.shape not in ((2,), (3,)) or not np.all(np.isfinite(n)):
        raise ValueError(f"wall normal must be 2 or 3 finite numbers, got {list(normal)!r}")
    norm = float(math.hypot(*n))
    if norm < 1e-9:
        raise ValueError(f"wall normal must be non-zero, got {n.tolist()}")
    return tuple(float(v / norm) for v in n)


@dataclass(frozen=True)
class Wall:
    """A spring wall in the task space: a line of the plane (2-D) or a plane in space (3-D).

    Attributes:
        point: a point on the wall surface, (x, y) or (x, y, z) [m].
        normal: outward unit normal (toward the arm), as many components as ``point``;
            normalised on construction.
        stiffness: K_e [N/m], > 0.
        model: one of :data:`CONTACT_MODELS`.
        damping: D [N s/m] of ``kelvin_voigt``, ≥ 0.
        hunt_crossley_damping: d [s/m] of ``hunt_crossley``, ≥ 0.

    Raises:
        ValueError: any value out of range or non-finite.
    """

    point: tuple[float, ...]
    normal: tuple[float, ...]
    stiffness: float = paper.WALL_STIFFNESS
    model: str = "ideal_spring"
    damping: float = 0.0
    hunt_crossley_damping: float = 0.0

    def __post_init__(self) -> None:
        point = tuple(float(v) for v in self.point)
        if len(point) not in (2, 3) or not all(math.isfinite(v) for v in point):
            raise ValueError(
                f"wall point must be 2 or 3 finite numbers, got {list(self.point)!r}"
            )
        if max(abs(v) for v in point) > MAX_WALL_COORDINATE:
            raise ValueError(
                f"wall point {list(point)!r} m is outside ±{MAX_WALL_COORDINATE:g} m"
            )
        object.__setattr__(self, "point", point)
        object.__setattr__(self, "normal", _unit_normal(self.normal))
        if len(self.normal) != len(point):
            raise ValueError(
                f"wall point and normal need the same number of components, got {len(point)} "
                f"and {len(self.normal)}"
            )
        if not (math.isfinite(self.stiffness) and self.stiffness > 0):
            raise ValueError(f"wall stiffness must be finite and > 0, got {self.stiffness!r}")
        if self.model not in CONTACT_MODELS:
            raise ValueError(
                f"contact model must be one of {', '.join(CONTACT_MODELS)}; got {self.model!r}"
            )
        for name in ("damping", "hunt_crossley_damping"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"wall {name} must be finite and >= 0, got {value!r}")

    @property
    def uses_rate(self) -> bool:
        """True when the force depends on the penetration rate ẋ."""
        return self.model != "ideal_spring"

    def penetration(self, tip: Sequence[float]) -> float:
        """x = (p_wall − p_tip)·n [m], > 0 inside the wall (2 or 3 components)."""
        return sum(n * (w - p) for n, w, p in zip(self.normal, self.point, tip, strict=True))

    def penetration_rate(self, tip_velocity: Sequence[float]) -> float:
        """ẋ = −n·ṗ_tip [m/s], > 0 moving into the wall (2 or 3 components)."""
        return -sum(n * v for n, v in zip(self.normal, tip_velocity, strict=True))

    def force(self, x: float, x_rate: float = 0.0) -> float:
        """Magnitude f ≥ 0 [N] of the push along n for penetration x [m] and rate ẋ [m/s]."""
        if not x > 0.0:
            return 0.0
        k = self.stiffness
        if self.model == "ideal_spring":
            return k * x
        if self.model == "kelvin_voigt":
            return max(k * x + self.damping * x_rate, 0.0)
        return max(k * x * (1.0 + self.hunt_crossley_damping * x_rate), 0.0)

    def potential_energy(self, x: float) -> float:
        """½ K_e x² [J] stored in the spring (x > 0), the conservative part of every model."""
        return 0.5 * self.stiffness * x * x if x > 0.0 else 0.0

    def moved(self, point: Sequence[float], normal: Sequence[float]) -> Wall:
        """The same wall at a new point and normal."""
        return Wall(
            point=tuple(point),
            normal=tuple(normal),
            stiffness=self.stiffness,
            model=self.model,
            damping=self.damping,
            hunt_crossley_damping=self.hunt_crossley_damping,
        )


def check_substep(wall: Wall, inverse_mass: float, substep: float, period: float) -> None:
    """Refuse an RK4 ``substep`` [s] too coarse for the contact oscillation of ``wall``.

    In contact the tip is a mass-spring(-damper) whose fastest rate is bounded by
    ω = √(K_e / m) + D / m [rad/s], with 1/m = ``inverse_mass`` the largest eigenvalue of
    J H⁻¹ Jᵀ [1/kg] (the lightest direction). Accuracy needs ω·h ≤ :data:`ACCURATE_OMEGA_STEP`.

    Raises:
        ValueError: the step is too large; the message names the largest stable substep that
            divides ``period``.
    """
    omega = math.sqrt(wall.stiffness * inverse_mass)
    if wall.model == "kelvin_voigt":
        omega += wall.damping * inverse_mass
    if omega * substep <= ACCURATE_OMEGA_STEP:
        return
    n = math.ceil(period * omega / ACCURATE_OMEGA_STEP)
    raise ValueError(
        f"substep {substep:g} s is too large for the wall (K_e = {wall.stiffness:g} N/m, contact "
        f"rate {omega:.4g} rad/s, omega*h = {omega * substep:.3g} > {ACCURATE_OMEGA_STEP}): "
        f"RK4 stays accurate for substep <= {ACCURATE_OMEGA_STEP / omega:.4g} s; "
        # repr, not a rounded figure: the value must divide the period when copied as printed
        f"use substep {period / n!r} ({n} per publish period)"
    )
