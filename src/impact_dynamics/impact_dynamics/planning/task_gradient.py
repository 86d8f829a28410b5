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

Per criterion (its module in :mod:`.criteria`; h1, K_e, v₀ as in
:class:`.indices.ImpactConditions`; α = H⁻¹ K_D w, β = H⁻¹ K_D b, γ = M J β, β' = β − B γ):

- a_x/h1: uᵀ ∂J α + (M u)ᵀ ∂J β' − γᵀ ∂J w − αᵀ ∂H b − β'ᵀ ∂H w;
- uᵀ M⁻¹ u: 2 uᵀ ∂J b − bᵀ ∂H b (effective mass, c_x);
- peak penetration: through a_x and c_x, its partial derivatives by central differences;
- uᵀ M u: −(2 (M u)ᵀ ∂J w − wᵀ ∂H w); uᵀ K_T u: −2 (K_T u)ᵀ ∂J K_D⁻¹ Jᵀ K_T u.

The tests compare these with finite differences of the criteria.
"""

from __future__ import annotations

import numpy as np

from ..measures.task_batch import TaskBatch
from ..model.serial_chain import ChainState, SerialChain
from .criteria.base import Criterion, GradientTerms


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
    criterion: Criterion,
    h1: float,
    wall_stiffness: float,
    v0: float,
) -> np.ndarray:
    """∂f/∂θ (n×N) of the criterion f = ``criterion.value`` (the same h1, K_e [N/m], v₀ [m/s])
    at the configurations of ``state`` and ``task`` (built from the same θ): the criterion's
    terms (:meth:`.criteria.base.Criterion.gradient`) through the joint twists and inertias."""
    terms = GradientTerms(task, np.broadcast_to(task.u[:, None], task.Mu.shape))
    with np.errstate(divide="ignore", invalid="ignore"):
        criterion.gradient(terms, h1, wall_stiffness, v0)
        grad = jacobian_forms(chain, state, np.stack(terms.e, 1), np.stack(terms.x, 1)).sum(1)
        grad -= inertia_forms(chain, state, np.stack(terms.p, 1), np.stack(terms.r, 1)).sum(1)
    return grad
