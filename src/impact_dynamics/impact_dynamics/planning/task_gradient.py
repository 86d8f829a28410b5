"""Analytic joint-space gradients of the planner's criteria, batched along the last axis.

The n-joint planner's ascent (:mod:`.null_space_search`) needs ∂f/∂θ of its criterion f for
many configurations; forward differences cost n + 1 evaluations each, this one pass costs a
few. With B = H⁻¹ Jᵀ, b = B u, w = J_H⁺ u = B M u (eq. 6), every criterion's derivative along
θₖ is a sum of two kinds of terms (the chain rule through H⁻¹ and M = (J H⁻¹ Jᵀ)⁻¹):

- eᵀ (∂J/∂θₖ) x: the change of the tip velocity J x under a change of θₖ. With the joint
  twists Sⱼ = (zⱼ, pⱼ × zⱼ) (world axes, velocities at the origin), joints j ≥ k turn with
  θₖ, dSⱼ = Sₖ × Sⱼ, and the tip moves by Jₖ, so
  ∂(J x)/∂θₖ = [Sₖ × Σ_{j≥k} xⱼ Sⱼ] at the tip + ω(x) × Jₖ;
- xᵀ (∂H/∂θₖ) y: with Vₖ(x) = Σ_{j≤k} xⱼ Sⱼ the twist of body k and Pₖ(x) = Σ_{i≥k} Iᵢ Vᵢ(x)
  the momentum of bodies k…n−1 (spatial inertias Iᵢ), xᵀ (∂H/∂θₖ) y
  = −(Sₖ × Vₖ(x)) · Pₖ(y) − (Sₖ × Vₖ(y)) · Pₖ(x) (bodies k… turn rigidly with θₖ).

Per criterion (h1, K_e, v₀ as in :class:`.indices.ImpactConditions`; α = H⁻¹ K_D w,
β = H⁻¹ K_D b, γ = M J β, β' = β − B γ):

- a_x/h1: uᵀ ∂J α + (M u)ᵀ ∂J β' − γᵀ ∂J w − αᵀ ∂H b − β'ᵀ ∂H w;
- uᵀ M⁻¹ u: 2 uᵀ ∂J b − bᵀ ∂H b (effective mass, c_x);
- peak penetration: through a_x and c_x, its partial derivatives by central differences;
- uᵀ M u: −(2 (M u)ᵀ ∂J w − wᵀ ∂H w); uᵀ K_T u: −2 (K_T u)ᵀ ∂J K_D⁻¹ Jᵀ K_T u.

The tests compare these with finite differences of the criteria.
"""

from __future__ import annotations

import numpy as np

from ..measures.impact_1d import peak_penetration_batch
from ..model.serial_chain import ChainState, SerialChain
from .task_batch import TaskBatch

#: Relative step of the central differences of the peak penetration in a_x and c_x.
PEAK_STEP = 1e-6


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the first axis (broadcasting the others), component by component."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        np.multiply(a[j], b[k], out=out[i])
        out[i] -= a[k] * b[j]
    return out


def _sums(triangle: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Σₖ triangle[i, k] x[:, k] along axis 1 of x (3×n×…): prefix or suffix sums (einsum:
    a BLAS product this large would start threads)."""
    return np.einsum("ik,akpn->aipn", triangle, x)


def inertia_forms(
    chain: SerialChain, state: ChainState, x: np.ndarray, y: np.ndarray
) -> np.ndarray:
    """xᵀ (∂H/∂θₖ) y for joint-space vectors x, y (n×P×N): n×P×N [kg m²/rad] (see module)."""
    P = x.shape[1]
    both = np.concatenate((x, y), axis=1)[None]  # 1×n×2P×N
    z = state.z[:, :, None]
    v = -state.zp[:, :, None]  # pⱼ × zⱼ
    lower = chain.suffix.T  # Σ over j ≤ k
    Vw = _sums(lower, z * both)  # twists of the bodies, 3×n×2P×N
    Vv = _sums(lower, v * both)
    first = state.first[:, :, None]
    linear = chain.masses[None, :, None, None] * Vv + _cross(Vw, first)
    angular = np.einsum("kabn,bkpn->akpn", state.inertia, Vw) + _cross(first, Vv)
    # momenta of the bodies k…
    linear, angular = _sums(chain.suffix, linear), _sums(chain.suffix, angular)
    Tw = _cross(z, Vw)  # Sₖ × Vₖ
    Tv = _cross(z, Vv) + _cross(v, Vw)
    d_xy = np.einsum("akpn,akpn->kpn", Tw[:, :, :P], angular[:, :, P:]) + np.einsum(
        "akpn,akpn->kpn", Tv[:, :, :P], linear[:, :, P:]
    )
    d_yx = np.einsum("akpn,akpn->kpn", Tw[:, :, P:], angular[:, :, :P]) + np.einsum(
        "akpn,akpn->kpn", Tv[:, :, P:], linear[:, :, :P]
    )
    return -(d_xy + d_yx)


def jacobian_forms(
    chain: SerialChain, state: ChainState, e: np.ndarray, x: np.ndarray
) -> np.ndarray:
    """eᵀ (∂J/∂θₖ) x for task vectors e (m×P×N) and joint-space vectors x (n×P×N):
    n×P×N [m/rad²] (see module)."""
    rows = list(chain.task_axes)
    e3 = np.zeros((3, *e.shape[1:]))
    e3[rows] = e
    x = x.copy()
    x[chain.tip_joint + 1 :] = 0.0  # joints after the tip's body do not move it
    z = state.z[:, :, None]
    v = -state.zp[:, :, None]
    Vw = _sums(chain.suffix, z * x[None])  # Σ_{j≥k} xⱼ Sⱼ, 3×n×P×N
    Vv = _sums(chain.suffix, v * x[None])
    Tw = _cross(z, Vw)
    Tv = _cross(z, Vv) + _cross(v, Vw)
    velocity = Tv + _cross(Tw, state.tip[:, None, None]) + _cross(Vw[:, :1], state.J[:, :, None])
    return np.einsum("akpn,apn->kpn", velocity, e3)


def criterion_gradient(
    chain: SerialChain,
    state: ChainState,
    task: TaskBatch,
    criterion: str,
    h1: float,
    wall_stiffness: float,
    v0: float,
) -> np.ndarray:
    """∂f/∂θ (n×N) of the criterion f = :meth:`.TaskBatch.criterion` (the same h1, K_e [N/m],
    v₀ [m/s]) at the configurations of ``state`` and ``task`` (built from the same θ)."""
    u = np.broadcast_to(task.u[:, None], task.Mu.shape)
    b, w, Mu = task.b, task.w, task.Mu
    e_list: list[np.ndarray] = []  # pairs of eᵀ ∂J x
    x_list: list[np.ndarray] = []
    p_list: list[np.ndarray] = []  # pairs of −pᵀ ∂H r
    r_list: list[np.ndarray] = []
    with np.errstate(divide="ignore", invalid="ignore"):
        if criterion in ("a_x", "peak_penetration"):
            scale = h1
            if criterion == "peak_penetration":
                a = np.maximum(h1 * task.a_x, 0.0)
                c = wall_stiffness * task.minv_uu
                da, dc = a * PEAK_STEP + 1e-300, c * PEAK_STEP
                peak = peak_penetration_batch
                d_a = (peak(a + da, c, v0) - peak(a - da, c, v0)) / (2 * da)
                d_c = (peak(a, c + dc, v0) - peak(a, c - dc, v0)) / (2 * dc)
                scale = np.where(h1 * task.a_x > 0.0, d_a * h1, 0.0)
                _mass_terms(e_list, x_list, p_list, r_list, u, b, d_c * wall_stiffness)
            kd = task.kd[:, None]
            alpha = np.einsum("ijn,jn->in", task.H_inv, kd * w)
            beta = np.einsum("ijn,jn->in", task.H_inv, kd * b)
            gamma = np.einsum("abn,bn->an", task.M, np.einsum("ain,in->an", task.J, beta))
            beta2 = beta - np.einsum("ian,an->in", task.B, gamma)
            e_list += [scale * u, scale * Mu, -scale * gamma]
            x_list += [alpha, beta2, w]
            p_list += [scale * alpha, scale * beta2]
            r_list += [b, w]
        elif criterion == "effective_mass":
            _mass_terms(e_list, x_list, p_list, r_list, u, b, -1.0 / task.minv_uu**2)
        elif criterion == "k_x_over_m_x":
            kt, ml = task.kt_uu, task.m_locked
            xt = task.K_T_u
            r = np.einsum("ain,an->in", task.J, xt) / task.kd[:, None]
            e_list += [(-2.0 / ml) * xt, (2.0 * kt / ml**2) * Mu]
            x_list += [r, w]
            p_list += [(kt / ml**2) * w]
            r_list += [w]
        else:
            raise ValueError(f"unknown criterion {criterion!r}")
        grad = jacobian_forms(chain, state, np.stack(e_list, 1), np.stack(x_list, 1)).sum(1)
        grad -= inertia_forms(chain, state, np.stack(p_list, 1), np.stack(r_list, 1)).sum(1)
    return grad


def _mass_terms(
    e_list: list[np.ndarray],
    x_list: list[np.ndarray],
    p_list: list[np.ndarray],
    r_list: list[np.ndarray],
    u: np.ndarray,
    b: np.ndarray,
    weight: np.ndarray,
) -> None:
    """Append weight × ∂(uᵀ M⁻¹ u) = weight × (2 uᵀ ∂J b − bᵀ ∂H b)."""
    e_list.append(2.0 * weight * u)
    x_list.append(b)
    p_list.append(weight * b)
    r_list.append(b)
