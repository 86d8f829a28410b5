"""Batched local ascents of the n-joint planner on the self-motion S(p) of a contact point.

Both keep every row on S(p) (each step is brought back by the inverse kinematics of
:mod:`.null_space_search`) and inside the joint limits, hold the joints whose limit is active
(:func:`active_set`), limit a step to ``MAX_STEP`` rad and to the first limit it meets, and
keep a step when it raises the criterion f by at least ARMIJO of its predicted rise (else the
next try is half as long); a row whose step falls below ``MIN_STEP`` rad has converged (a
Newton row also when its full step's predicted rise is below ``CONVERGED_RISE`` |f|).

- :class:`QuasiNewton`: the model's Hessian is a BFGS approximation of the Lagrangian's (with
  Powell's damping), from the analytic gradients alone: one evaluation per row and step, for
  many rows;
- :class:`Newton`: the Hessian of the Lagrangian on the tangent space, by differences of the
  analytic gradient along an orthonormal basis Z of the null space of J (n − m more rows per
  evaluation), made negative definite by the absolute values of its eigenvalues. It converges
  in a few steps also on the narrow ridges of a_x near singular configurations, where BFGS
  needs dozens: for the few best rows, whose extra evaluations cost little more than numpy's
  per-call overhead.

``search`` is the :class:`.null_space_search.NullSpaceSearch` of the request (its ``gradient``:
rows → criterion, gradient, J).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, Protocol

import numpy as np


class SearchSpace(Protocol):
    """What the steppers read of the request's search (implemented by
    :class:`.null_space_search.NullSpaceSearch`, which this module does not import: the search
    uses the steppers, not the other way round): the joint limits [rad], the contact point [m],
    the tip tolerance [m], the chain, the inverse kinematics and the criterion's gradient."""

    lower: np.ndarray
    upper: np.ndarray
    point: np.ndarray
    tolerance: float
    retract_iterations: int
    chain: Any

    def project(self, q: np.ndarray, iterations: int, *args: Any) -> Any:
        """Inverse kinematics of the rows of q onto the point."""

    def gradient(self, q: np.ndarray) -> Any:
        """Criterion, gradient, J and tip of the rows of q."""

#: Length [rad] of a quasi-Newton row's first step (its largest joint change), the largest
#: step of any joint, and the smallest before a row counts as converged.
INITIAL_STEP = 0.2
MAX_STEP = 0.4
MIN_STEP = 1e-8
#: Fraction of the predicted rise a step must achieve.
ARMIJO = 1e-4
#: Damping λ² [m²] of the least-squares multipliers.
DAMPING = 1e-8
#: Difference step of the Newton Hessian along the tangent basis [rad].
HESSIAN_STEP = 1e-6
#: A Newton row has converged when its model's full step would raise f by less than this
#: fraction of |f| (the Newton decrement gᵀd).
CONVERGED_RISE = 1e-9


def solve_jjt(J: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """(J Jᵀ + λ² I)⁻¹ rhs for J (K×m×n) and rhs (K×m)."""
    JJt = np.einsum("kai,kbi->kab", J, J) + DAMPING * np.eye(J.shape[1])
    return np.linalg.solve(JJt, rhs[..., None])[..., 0]


def multipliers(g: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Least-squares multipliers λ (K×m) of the tip constraint: g ≈ Jᵀ λ."""
    return solve_jjt(J, np.einsum("kai,ki->ka", J, g))


def active_set(
    q: np.ndarray, g: np.ndarray, J: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """Joints held at a limit (K×n bool): on the limit, with the gradient of the Lagrangian
    g − Jᵀλ (λ the least-squares multipliers of the other joints) pushing them out."""
    span = upper - lower
    at_upper = q >= upper - 1e-9 * span
    at_lower = q <= lower + 1e-9 * span
    active = (at_upper & (g > 0)) | (at_lower & (g < 0))
    for _ in range(2):  # release the joints whose multiplier has the wrong sign
        Jf = J * ~active[:, None, :]
        r = g - np.einsum("kai,ka->ki", J, multipliers(g * ~active, Jf))
        active = (at_upper & (r > 0)) | (at_lower & (r < 0))
    return active


def _outward(search: SearchSpace, q: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Joints (K×n) on a limit that the step d (K×n) would take out of it."""
    span = search.upper - search.lower
    return ((q >= search.upper - 1e-9 * span) & (d > 0)) | (
        (q <= search.lower + 1e-9 * span) & (d < 0)
    )


def _newton_direction(
    Z: np.ndarray, B_inv: np.ndarray, gr: np.ndarray, active: np.ndarray
) -> np.ndarray:
    """Z y (K×n) with y = argmax grᵀy − ½ yᵀ B y subject to eᵢᵀ Z y = 0 for the active joints
    i (the rows of C = Z on them, by the multipliers μ); B⁻¹ given (K×d×d)."""
    n = Z.shape[1]
    C = Z * active[:, :, None]  # K×n×d
    CB = np.einsum("kid,kde->kie", C, B_inv)
    S = np.einsum("kie,kje->kij", CB, C)
    ridge = 1e-12 * np.einsum("kii->k", S) + 1e-300  # more held joints than dimensions
    S = S + np.eye(n) * (~active[:, None, :] + ridge[:, None, None])
    mu = np.linalg.solve(S, np.einsum("kie,ke->ki", CB, gr)[..., None])[..., 0]
    y = np.einsum("kde,ke->kd", B_inv, gr - np.einsum("kid,ki->kd", C, mu))
    return np.einsum("kid,kd->ki", Z, y) * ~active


def _step_length(
    search: SearchSpace, q: np.ndarray, d: np.ndarray, scale: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """α (K): ``scale`` of the step d (K×n), at most MAX_STEP [rad] on any joint and stopping
    at the first limit; and the largest |dᵢ| (K)."""
    room = np.where(d > 0, search.upper - q, np.where(d < 0, search.lower - q, np.inf))
    with np.errstate(divide="ignore", invalid="ignore"):
        to_limit = np.min(np.where(d != 0, room / d, np.inf), axis=1)
    largest = np.max(np.abs(d), axis=1)
    alpha = scale * np.minimum(1.0, MAX_STEP / np.maximum(largest, 1e-300))
    return np.minimum(alpha, np.maximum(to_limit, 0.0)), largest


@dataclass
class _Rows:
    """Per-row arrays of an ascent (the first axis is the row)."""

    q: np.ndarray  # K×n [rad]
    f: np.ndarray  # K
    g: np.ndarray  # K×n
    J: np.ndarray  # K×m×n
    scale: np.ndarray  # K: fraction of the model's step tried next
    done: np.ndarray  # K

    def keep(self, rows: np.ndarray) -> _Rows:
        """The same ascent on ``rows`` only."""
        return type(self)(*(getattr(self, f.name)[rows] for f in fields(self)))

    def _try(
        self, search: SearchSpace, idx: np.ndarray, d: np.ndarray, evaluate: Callable
    ) -> tuple[np.ndarray, np.ndarray, tuple]:
        """Try the steps d (K×n) of the rows idx.

        Returns:
            which rows improved, which stalled (refused with a step below MIN_STEP), and
            ``evaluate(search, trials)`` (the trials first, their tips last).
        """
        q = self.q[idx]
        d = np.where(_outward(search, q, d), 0.0, d)  # a joint on its limit stays there
        alpha, largest = _step_length(search, q, d, self.scale[idx])
        rise = alpha * np.einsum("ki,ki->k", self.g[idx], d)
        trial, _ = search.project(q + alpha[:, None] * d, search.retract_iterations, False)
        out = evaluate(search, trial)
        err = np.linalg.norm(out[-1] - search.point, axis=1)
        f, ft = self.f[idx], out[1]
        better = (err <= search.tolerance) & (ft - f >= ARMIJO * rise) & (ft > f)
        self.scale[idx] = np.where(better, 1.0, 0.5 * self.scale[idx])
        return better, ~better & (alpha * largest < MIN_STEP), out


@dataclass
class QuasiNewton(_Rows):
    """BFGS ascent (see the module). B approximates −∇²L (positive definite)."""

    B: np.ndarray  # K×n×n
    fresh: np.ndarray  # K: B is still the initial scaled identity

    @classmethod
    def start(cls, search: SearchSpace, q: np.ndarray) -> QuasiNewton:
        """The ascent from the rows of q (on S(p))."""
        f, g, J, _ = search.gradient(q)
        K, n = q.shape
        return cls(
            q=q, f=f, g=g, J=J, scale=np.ones(K), done=~np.isfinite(f),
            B=np.broadcast_to(np.eye(n), (K, n, n)).copy(), fresh=np.ones(K, dtype=bool),
        )

    @staticmethod
    def _evaluate(search: SearchSpace, q: np.ndarray) -> tuple:
        return (q, *search.gradient(q))

    def step(self, search: SearchSpace) -> bool:
        """One step of the rows not converged; False when all have converged."""
        idx = np.flatnonzero(~self.done)
        if idx.size == 0:
            return False
        q, g, J, B, fresh = self.q[idx], self.g[idx], self.J[idx], self.B[idx], self.fresh[idx]
        n = q.shape[1]
        free = ~active_set(q, g, J, search.lower, search.upper)
        gf, Jf = g * free, J * free[:, None, :]
        # the first model is σ I with σ = |projected gradient| / INITIAL_STEP
        G = gf - np.einsum("kai,ka->ki", Jf, multipliers(gf, Jf))
        sigma = np.where(fresh, np.linalg.norm(G, axis=1) / INITIAL_STEP, 1.0)
        Bf = B * (free[:, :, None] & free[:, None, :]) + np.eye(n) * ~free[:, None, :]
        Bf = np.where(fresh[:, None, None], Bf * np.maximum(sigma, 1e-12)[:, None, None], Bf)
        # a small ridge keeps the solve regular when BFGS has made B nearly singular
        ridge = 1e-10 * np.einsum("kii->k", Bf) / n + 1e-300
        rhs = np.concatenate((gf[..., None], np.swapaxes(Jf, 1, 2)), axis=2)  # [g, Jᵀ]
        X = np.linalg.solve(Bf + ridge[:, None, None] * np.eye(n), rhs)
        S = np.einsum("kai,kib->kab", Jf, X[:, :, 1:]) + DAMPING * np.eye(J.shape[1])
        lam = np.linalg.solve(S, np.einsum("kai,ki->ka", Jf, X[:, :, 0])[..., None])[..., 0]
        d = (X[:, :, 0] - np.einsum("kia,ka->ki", X[:, :, 1:], lam)) * free
        better, stalled, (trial, ft, gt, Jt, _) = self._try(search, idx, d, self._evaluate)
        won = np.flatnonzero(better)
        if won.size:  # BFGS update with y = −(∇L(new) − ∇L(old)), λ the new multipliers
            s = trial[won] - q[won]
            lam = multipliers(gt[won], Jt[won])
            y = (g[won] - gt[won]) + np.einsum("kai,ka->ki", Jt[won] - J[won], lam)
            Bw = np.where(fresh[won, None, None], Bf[won], B[won])
            Bs = np.einsum("kij,kj->ki", Bw, s)
            sBs = np.einsum("ki,ki->k", s, Bs)
            sy = np.einsum("ki,ki->k", s, y)
            theta = np.where(sy >= 0.2 * sBs, 1.0, 0.8 * sBs / np.maximum(sBs - sy, 1e-300))
            y = theta[:, None] * y + (1.0 - theta[:, None]) * Bs
            sy = np.einsum("ki,ki->k", s, y)
            rows = idx[won]
            self.B[rows] = (
                Bw
                - np.einsum("ki,kj->kij", Bs, Bs) / np.maximum(sBs, 1e-300)[:, None, None]
                + np.einsum("ki,kj->kij", y, y) / np.maximum(sy, 1e-300)[:, None, None]
            )
            self.q[rows], self.f[rows], self.g[rows], self.J[rows] = (
                trial[won], ft[won], gt[won], Jt[won]
            )
            self.fresh[rows] = False
            broken = rows[~np.all(np.isfinite(self.B[rows]), axis=(1, 2))]
            self.B[broken], self.fresh[broken] = np.eye(n), True
        # a model refused three times in a row (or stalled): start afresh from a gradient step
        self.done[idx] = stalled & fresh
        reset = idx[~better & ~fresh & (stalled | (self.scale[idx] < 0.2))]
        self.fresh[reset], self.scale[reset] = True, 1.0
        self.B[reset] = np.eye(n)
        return True


@dataclass
class Newton(_Rows):
    """Newton ascent on the tangent space (see the module)."""

    Z: np.ndarray  # K×n×d: orthonormal basis of the null space of J
    hessian: np.ndarray  # K×d×d: Zᵀ ∇²L Z

    @classmethod
    def start(cls, search: SearchSpace, q: np.ndarray) -> Newton:
        """The ascent from the rows of q (on S(p))."""
        _, f, g, J, Z, hessian, _ = cls._evaluate(search, q)
        K = q.shape[0]
        return cls(
            q=q, f=f, g=g, J=J, scale=np.ones(K), done=~np.isfinite(f), Z=Z, hessian=hessian
        )

    @staticmethod
    def _evaluate(search: SearchSpace, q: np.ndarray) -> tuple:
        """q, f, g, J, Z, the tangent Hessian and the tip, from one batch of K (d + 1) rows."""
        K, n = q.shape
        tip, J0 = search.chain.tip_and_jacobian(q)
        m = J0.shape[1]
        Z = np.swapaxes(np.linalg.svd(J0, full_matrices=True)[2][:, m:, :], 1, 2)  # K×n×d
        d = n - m
        probes = q[:, None, :] + HESSIAN_STEP * np.swapaxes(Z, 1, 2)
        rows = np.concatenate((q[:, None, :], probes), axis=1)
        f, g, J, _ = search.gradient(rows.reshape(-1, n))
        f, g, J = f.reshape(K, d + 1), g.reshape(K, d + 1, n), J.reshape(K, d + 1, m, n)
        lam = multipliers(g[:, 0], J[:, 0])
        grad_l = g - np.einsum("kpai,ka->kpi", J, lam)  # ∇L at q and at the probes
        diff = (grad_l[:, 1:] - grad_l[:, :1]) / HESSIAN_STEP  # K×d×n
        hessian = np.einsum("kid,kei->kde", Z, diff)
        hessian = 0.5 * (hessian + np.swapaxes(hessian, 1, 2))
        # a probe past a singular configuration: a scaled gradient step instead
        bad = ~np.all(np.isfinite(f), axis=1) | ~np.all(np.isfinite(hessian), axis=(1, 2))
        if np.any(bad):
            G = np.linalg.norm(np.einsum("kid,ki->kd", Z[bad], g[bad, 0]), axis=1)
            hessian[bad] = -np.eye(d) * (G / INITIAL_STEP + 1e-300)[:, None, None]
        return q, f[:, 0], g[:, 0], J[:, 0], Z, hessian, tip

    def step(self, search: SearchSpace) -> bool:
        """One step of the rows not converged; False when all have converged."""
        idx = np.flatnonzero(~self.done)
        if idx.size == 0:
            return False
        q, g, J, Z = self.q[idx], self.g[idx], self.J[idx], self.Z[idx]
        active = active_set(q, g, J, search.lower, search.upper)
        # −H made positive definite: |eigenvalues|, floored
        w, V = np.linalg.eigh(-self.hessian[idx])
        w = np.maximum(np.abs(w), 1e-8 * np.max(np.abs(w), axis=1, keepdims=True) + 1e-300)
        B_inv = np.einsum("kij,kj,klj->kil", V, 1.0 / w, V)
        gr = np.einsum("kid,ki->kd", Z, g)
        d = _newton_direction(Z, B_inv, gr, active)
        outward = _outward(search, q, d)
        if np.any(outward):  # the step would leave a limit: hold that joint too
            d = _newton_direction(Z, B_inv, gr, active | outward)
        flat = np.einsum("ki,ki->k", g, d) <= CONVERGED_RISE * np.abs(self.f[idx])
        if np.any(flat):
            self.done[idx[flat]] = True
            idx, d = idx[~flat], d[~flat]
            if idx.size == 0:
                return False
        better, stalled, (trial, ft, gt, Jt, Zt, Ht, _) = self._try(
            search, idx, d, self._evaluate
        )
        self.done[idx] = stalled
        rows = idx[better]
        self.q[rows], self.f[rows], self.g[rows], self.J[rows] = (
            trial[better], ft[better], gt[better], Jt[better]
        )
        self.Z[rows], self.hessian[rows] = Zt[better], Ht[better]
        return True
