"""The damping law of Section 3.4 for a 2-D task in closed form, on plain Python floats.

The same quantities as :func:`~impact_dynamics.law.operational.operational_inertia`,
:func:`~impact_dynamics.law.damping.scaled_damping_torque`,
:func:`~impact_dynamics.measures.indices.damping_map` /
:func:`~impact_dynamics.measures.indices.effective_damping`
and :func:`~impact_dynamics.law.operational.effective_mass_free` / ``_locked``, written out for
m = 2 task rows and n joints so one control cycle costs a few microseconds: at these sizes each
numpy call costs more than the arithmetic it does. Those numpy functions remain the reference;
the tests check this module against them.

With B = H⁻¹ Jᵀ (n×2):

- M⁻¹ = J B (eq. 8), inverted as a 2×2 (damped as (M⁻¹ + λ² I)⁻¹ when ill-conditioned);
- J_H⁺ = B M (eq. 6);
- τ_D = −K_D θ̇ (eq. 16), τ_Dp = Jᵀ (J_H⁺ᵀ τ_D), τ_Dh = τ_D − τ_Dp (eq. 17);
- a_x = uᵀ A u = h1 (B u)ᵀ K_D (J_H⁺ u) (eqs. 33–35, using J H⁻¹ = Bᵀ);
- effective masses 1/(uᵀ M⁻¹ u) (frictionless wall) and uᵀ M u (eq. 15, tangent locked).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from .operational import SINGULAR_CONDITION, damping_lambda2


class DampingCycle(NamedTuple):
    """One evaluation of the law (torques [N m]); a named tuple, cheap to build at 1 kHz. The
    answer of :func:`damping_cycle_2d` and of :func:`.damping_nd.damping_cycle`.

    Attributes:
        net: h1 τ_Dp (eq. 18).
        null: h2 τ_Dh (eq. 19).
        a_x: effective damping along u, h1 included [1/s] (eq. 35).
        effective_mass: 1/(uᵀ M⁻¹ u) [kg].
        effective_mass_locked: uᵀ M u [kg] (eq. 15).
        condition: cond(J H⁻¹ Jᵀ).
        damped: True when M was computed as (M⁻¹ + λ² I)⁻¹.
    """

    net: tuple[float, ...]
    null: tuple[float, ...]
    a_x: float
    effective_mass: float
    effective_mass_locked: float
    condition: float
    damped: bool


def closed_form_law(m: int, gravity_compensation: bool) -> bool:
    """Whether the controller computes the law by :func:`damping_cycle_2d` (True: a task of
    m = 2 axes and no gravity torque to compensate) or by the numpy
    :func:`.damping_nd.damping_cycle`: the one rule of the controller
    (``impact_control.law``) and of the path model that predicts it
    (:mod:`..linear.path_impact`), so the prediction runs the controller's own arithmetic."""
    return m == 2 and not gravity_compensation


def damped_free_mass(u_minv_u: float, lam_max: float, max_condition: float) -> float:
    """1/(uᵀ M⁻¹ u) [kg], with uᵀ M⁻¹ u [1/kg] floored at λ_max(M⁻¹)/max_condition, the floor
    of the damped pseudoinverse (:func:`.operational.damping_lambda2`), so a direction the arm
    cannot move in gives a large finite mass; inf when M⁻¹ vanishes."""
    floor = max(lam_max, 0.0) / max_condition
    return 1.0 / max(u_minv_u, floor) if floor > 0.0 or u_minv_u > 0.0 else math.inf


def damping_cycle_2d(
    J: Sequence[Sequence[float]],
    H_inv: Sequence[Sequence[float]],
    kd: Sequence[float],
    dq: Sequence[float],
    h1: float,
    h2: float,
    u: tuple[float, float],
    *,
    max_condition: float = SINGULAR_CONDITION,
) -> DampingCycle:
    """Scaled net/null damping torque and the impact indices along u, in closed form.

    Args:
        J: the two task rows of the tip Jacobian, 2×n [m/rad].
        H_inv: H⁻¹, n×n [1/(kg m²)]; only its upper triangle is read (Pinocchio's
            ``computeMinverse`` fills that one).
        kd: diagonal of K_D, n values [N m s/rad].
        dq: joint rates θ̇, n values [rad/s].
        h1, h2: net and null scales (eqs. 18–19).
        u: unit impact direction (= −n, into the wall) in the task axes.
        max_condition: cond(M⁻¹) above which M is damped with λ² = λ_max(M⁻¹)/max_condition
            [1/kg], so the damped M⁻¹ + λ² I has a condition of at most about max_condition.

    The caller guarantees finite inputs of the right sizes (this runs at 1 kHz).
    """
    j0, j1 = J[0], J[1]
    n = len(kd)
    # B = H⁻¹ Jᵀ, with H⁻¹ symmetric from its upper triangle
    b0 = [0.0] * n
    b1 = [0.0] * n
    for i in range(n):
        row_i = H_inv[i]
        s0 = s1 = 0.0
        for k in range(n):
            h = row_i[k] if k >= i else H_inv[k][i]
            s0 += h * j0[k]
            s1 += h * j1[k]
        b0[i] = s0
        b1[i] = s1
    # M⁻¹ = J B = [[a, b], [b, d]]
    a = b = d = 0.0
    for i in range(n):
        a += j0[i] * b0[i]
        b += j0[i] * b1[i]
        d += j1[i] * b1[i]
    mean = 0.5 * (a + d)
    radius = math.hypot(0.5 * (a - d), b)
    lam_max, lam_min = mean + radius, mean - radius
    condition = lam_max / lam_min if lam_min > 0.0 else math.inf
    damped = not condition <= max_condition
    if damped:
        lam2 = damping_lambda2(lam_max, max_condition)
        a_d, d_d = a + lam2, d + lam2
    else:
        a_d, d_d = a, d
    det = a_d * d_d - b * b
    m00, m01, m11 = d_d / det, -b / det, a_d / det
    # J_H⁺ = B M (n×2)
    p0 = [b0[i] * m00 + b1[i] * m01 for i in range(n)]
    p1 = [b0[i] * m01 + b1[i] * m11 for i in range(n)]
    # τ_D = −K_D θ̇ and its split (eq. 17)
    tau = [-kd[i] * dq[i] for i in range(n)]
    y0 = y1 = 0.0
    for i in range(n):
        y0 += p0[i] * tau[i]
        y1 += p1[i] * tau[i]
    net_raw = [j0[i] * y0 + j1[i] * y1 for i in range(n)]
    net = tuple(h1 * net_raw[i] for i in range(n))
    null = tuple(h2 * (tau[i] - net_raw[i]) for i in range(n))
    # indices along u
    u0, u1 = u
    a_x = 0.0
    for i in range(n):
        a_x += (b0[i] * u0 + b1[i] * u1) * kd[i] * (p0[i] * u0 + p1[i] * u1)
    u_minv_u = a * u0 * u0 + 2.0 * b * u0 * u1 + d * u1 * u1
    m_free = damped_free_mass(u_minv_u, lam_max, max_condition)
    m_locked = m00 * u0 * u0 + 2.0 * m01 * u0 * u1 + m11 * u1 * u1
    return DampingCycle(net, null, h1 * a_x, m_free, m_locked, condition, damped)
