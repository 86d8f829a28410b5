"""The damping law of Section 3.4 for a task of any dimension m (3 for a spatial arm), n joints.

The same cycle as :func:`.closed_form_2d.damping_cycle_2d` (which stays the paper arm's fast
path), in a few numpy calls sized for the Panda (m = 3, n = 7), where a loop on Python floats
costs more than numpy's per-call overhead. With B = H⁻¹ Jᵀ (n×m):

- M⁻¹ = J B (eq. 8); M = (M⁻¹)⁻¹, or (M⁻¹ + λ² I)⁻¹ with λ² = λ_max(M⁻¹)/max_condition when
  cond(M⁻¹) > max_condition (the damped pseudoinverse near a singularity: the suite's one rule,
  :func:`.operational.damping_lambda2`, and the same floor on 1/(uᵀ M⁻¹ u) as the 2-D cycle,
  :func:`.closed_form_2d.damped_free_mass`);
- J_H⁺ = B M (eq. 6); τ_D = −K_D θ̇ (eq. 16), τ_Dp = Jᵀ (J_H⁺ᵀ τ_D), τ_Dh = τ_D − τ_Dp (eq. 17),
  scaled by h1, h2 (eqs. 18–19);
- a_x = h1 (B u)ᵀ K_D (J_H⁺ u) (eqs. 33–35), 1/(uᵀ M⁻¹ u) and uᵀ M u (eq. 15).

It answers with the 2-D cycle's :class:`.closed_form_2d.DampingCycle`. The reference functions
of :mod:`.operational`, :mod:`.damping` and :mod:`.indices` are what the tests compare it with.
"""

from __future__ import annotations

import math

import numpy as np

from .closed_form_2d import DampingCycle, damped_free_mass
from .operational import SINGULAR_CONDITION, damping_lambda2


def damping_cycle(
    J: np.ndarray,
    H_inv: np.ndarray,
    kd: np.ndarray,
    dq: np.ndarray,
    h1: float,
    h2: float,
    u: np.ndarray,
    *,
    max_condition: float = SINGULAR_CONDITION,
) -> DampingCycle:
    """Scaled net/null damping torque and the impact indices along u.

    Args:
        J: m×n tip position Jacobian [m/rad].
        H_inv: H⁻¹, n×n, symmetric [1/(kg m²)].
        kd: diagonal of K_D, n values [N m s/rad] (array).
        dq: joint rates θ̇, n values [rad/s] (array).
        h1, h2: net and null scales (eqs. 18–19).
        u: unit impact direction (= −n) in the task axes, m values.
        max_condition: cond(M⁻¹) above which M is damped.

    The caller guarantees finite inputs of the right sizes (this runs at 1 kHz).
    """
    B = H_inv @ J.T
    M_inv = J @ B
    if M_inv.shape == (3, 3):
        M, condition, lam_max = _inverse_sym3(M_inv.tolist(), max_condition)
    else:
        eig = np.linalg.eigvalsh(M_inv)
        lam_min, lam_max = float(eig[0]), float(eig[-1])
        condition = lam_max / lam_min if lam_min > 0.0 else math.inf
        if not condition <= max_condition:
            lam2 = damping_lambda2(lam_max, max_condition)
            M = np.linalg.inv(M_inv + lam2 * np.eye(M_inv.shape[0]))
        else:
            M = np.linalg.inv(M_inv)
    damped = not condition <= max_condition
    P = B @ M  # J_H⁺, n×m
    tau = -kd * dq
    net_raw = J.T @ (P.T @ tau)
    Bu = B @ u
    Pu = P @ u
    a_x = h1 * float(Bu @ (kd * Pu))
    u_minv_u = float(u @ (J @ Bu))
    m_free = damped_free_mass(u_minv_u, lam_max, max_condition)
    m_locked = float(u @ (M @ u))
    return DampingCycle(
        tuple((h1 * net_raw).tolist()),
        tuple((h2 * (tau - net_raw)).tolist()),
        a_x,
        m_free,
        m_locked,
        condition,
        damped,
    )


def _inverse_sym3(m: list[list[float]], max_condition: float) -> tuple[np.ndarray, float, float]:
    """(M⁻¹ or its damped version)⁻¹ of a symmetric 3×3 M⁻¹, in closed form on floats.

    Eigenvalues by the trigonometric solution of the characteristic cubic (O. K. Smith,
    "Eigenvalues of a symmetric 3 × 3 matrix", Comm. ACM 4(4), 1961); the inverse by the
    adjugate; the damping of :func:`.operational.damping_lambda2`. Returns (M, cond(M⁻¹), λ_max).
    """
    a, b, c = m[0]
    d, e = m[1][1], m[1][2]
    f = m[2][2]
    p1 = b * b + c * c + e * e
    q = (a + d + f) / 3.0
    p2 = (a - q) ** 2 + (d - q) ** 2 + (f - q) ** 2 + 2.0 * p1
    if p2 <= 0.0:
        lam_max = lam_min = q
    else:
        p = math.sqrt(p2 / 6.0)
        ba, bd, bf = (a - q) / p, (d - q) / p, (f - q) / p
        bb, bc, be = b / p, c / p, e / p
        r = 0.5 * (ba * (bd * bf - be * be) - bb * (bb * bf - be * bc) + bc * (bb * be - bd * bc))
        phi = math.acos(max(-1.0, min(1.0, r))) / 3.0
        lam_max = q + 2.0 * p * math.cos(phi)
        lam_min = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    condition = lam_max / lam_min if lam_min > 0.0 else math.inf
    if not condition <= max_condition:
        lam2 = damping_lambda2(lam_max, max_condition)
        a, d, f = a + lam2, d + lam2, f + lam2
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
    det = a * c00 + b * c01 + c * c02
    M = np.array(((c00, c01, c02), (c01, c11, c12), (c02, c12, c22))) / det
    return M, condition, lam_max
