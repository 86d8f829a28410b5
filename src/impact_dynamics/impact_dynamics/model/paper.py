"""The paper's constants: Table 1's damping, the test configuration and wall of Section 5.

One home for the numbers that every parameter table, the main job and the benchmarks default to
(``config/*.yaml`` are checked against them by a test). SI units; angles in degrees only where
the name says ``_DEG``.
"""

from __future__ import annotations

#: K_D, the diagonal of the joint damping matrix [N m s/rad] (Table 1).
KD: tuple[float, float, float] = (200.0, 150.0, 100.0)
#: The test configuration θ of Figures 4-6 [deg]; its tip is at :data:`WALL_POINT`.
TEST_Q_DEG: tuple[float, float, float] = (60.0, -60.0, -60.0)
#: A point of the wall [m]: the tip at :data:`TEST_Q_DEG` (Figure 3).
WALL_POINT: tuple[float, float] = (2.0, 0.0)
#: The wall's outward normal n (toward the arm); the impact direction is u = −n.
WALL_NORMAL: tuple[float, float] = (-1.0, 0.0)
#: The wall's stiffness K_e [N/m] (Figure 3).
WALL_STIFFNESS: float = 1e5
#: The approach speed v₀ of the tip along u at the impact [m/s], net motion only.
APPROACH_SPEED: float = 0.1
#: The net and null damping scales of the impact controller by default (eqs. 18, 19).
H1: float = 1.0
H2: float = 1.0
