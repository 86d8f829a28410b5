"""Small symmetric matrices batched along the last axis: Cholesky solves, inverses, eigenvalues.

The n-joint planner (:mod:`.null_space`) needs, for thousands of configurations per call, a
solve with the joint inertia H (n×n, n = 7 for the Panda) and the inverse and the condition
number of the m×m task matrices (m = 2 or 3). numpy's ``linalg`` functions do one LAPACK call
per matrix of a stack, which at these sizes costs more than the arithmetic; here a batch of N
matrices is one array of shape (n, n, N) (the batch last, each entry a contiguous row of N
values) and every step is one numpy operation over the whole batch. Units are the caller's.

Matrices that are not positive definite give NaN (Cholesky) or inf/NaN (inverses) entries,
without a warning: the callers mask them.
"""

from __future__ import annotations

import math

import numpy as np


def cholesky(A: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor L (n×n×N) of symmetric positive definite A (n×n×N), A = L Lᵀ;
    NaN columns from the first non-positive pivot on. Reads the lower triangle of A only."""
    n = A.shape[0]
    L = np.zeros_like(A)
    with np.errstate(invalid="ignore", divide="ignore"):
        for j in range(n):
            column = A[j:, j] - np.einsum("ikn,kn->in", L[j:, :j], L[j, :j])
            pivot = np.sqrt(column[0])
            L[j, j] = pivot
            L[j + 1 :, j] = column[1:] / pivot
    return L


def solve_lower(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Y with L Y = B, for lower-triangular L (n×n×N) and B (n×k×N) (forward substitution)."""
    n = L.shape[0]
    Y = np.empty(np.broadcast_shapes(B.shape, (n, 1, L.shape[-1])))
    with np.errstate(invalid="ignore", divide="ignore"):
        for i in range(n):
            Y[i] = (B[i] - np.einsum("kn,kjn->jn", L[i, :i], Y[:i])) / L[i, i]
    return Y


def solve_upper_transposed(L: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """X with Lᵀ X = Y, for lower-triangular L (n×n×N) and Y (n×k×N) (back substitution)."""
    n = L.shape[0]
    X = np.empty(np.broadcast_shapes(Y.shape, (n, 1, L.shape[-1])))
    with np.errstate(invalid="ignore", divide="ignore"):
        for i in range(n - 1, -1, -1):
            X[i] = (Y[i] - np.einsum("kn,kjn->jn", L[i + 1 :, i], X[i + 1 :])) / L[i, i]
    return X


def solve_spd(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b for symmetric positive definite A (m×m×N) and b (m×N), by Cholesky
    (written out for m = 2 and 3, the task dimensions)."""
    m = A.shape[0]
    if m > 3:
        L = cholesky(A)
        return solve_upper_transposed(L, solve_lower(L, b[:, None]))[:, 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        l00 = np.sqrt(A[0, 0])
        l10 = A[1, 0] / l00
        l11 = np.sqrt(A[1, 1] - l10 * l10)
        y0 = b[0] / l00
        y1 = (b[1] - l10 * y0) / l11
        if m == 2:
            x1 = y1 / l11
            return np.stack(((y0 - l10 * x1) / l00, x1))
        l20 = A[2, 0] / l00
        l21 = (A[2, 1] - l20 * l10) / l11
        l22 = np.sqrt(A[2, 2] - l20 * l20 - l21 * l21)
        x2 = (b[2] - l20 * y0 - l21 * y1) / (l22 * l22)
        x1 = (y1 - l21 * x2) / l11
        return np.stack(((y0 - l10 * x1 - l20 * x2) / l00, x1, x2))


def inverse_spd(A: np.ndarray) -> np.ndarray:
    """Inverse of symmetric positive definite A (m×m×N) by its Cholesky factor, A⁻¹ = L⁻ᵀ L⁻¹
    (relative error about ε cond(A), as LAPACK's); NaN where A is not positive definite."""
    m = A.shape[0]
    W = solve_lower(cholesky(A), np.eye(m)[:, :, None])  # L⁻¹
    return np.einsum("kin,kjn->ijn", W, W)


def largest_eigenvalue_sym(A: np.ndarray) -> np.ndarray:
    """The largest eigenvalue (N) of symmetric A (m×m×N): closed forms for m = 2 (mean plus
    radius) and m = 3 (the trigonometric solution of the characteristic cubic); numpy's
    ``eigvalsh`` otherwise. Relative error a few ε, up to about √ε where the largest two
    eigenvalues nearly coincide (the cubic's double root)."""
    m = A.shape[0]
    if m == 2:
        mean = 0.5 * (A[0, 0] + A[1, 1])
        return mean + np.hypot(0.5 * (A[0, 0] - A[1, 1]), A[0, 1])
    if m == 3:
        mean = (A[0, 0] + A[1, 1] + A[2, 2]) / 3.0
        d0, d1, d2 = A[0, 0] - mean, A[1, 1] - mean, A[2, 2] - mean
        off = A[0, 1] * A[0, 1] + A[0, 2] * A[0, 2] + A[1, 2] * A[1, 2]
        scale = np.sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * off) / 6.0)
        det = (
            d0 * (d1 * d2 - A[1, 2] * A[1, 2])
            - A[0, 1] * (A[0, 1] * d2 - A[1, 2] * A[0, 2])
            + A[0, 2] * (A[0, 1] * A[1, 2] - d1 * A[0, 2])
        )
        with np.errstate(invalid="ignore", divide="ignore"):
            half = np.clip(0.5 * det / (scale * scale * scale), -1.0, 1.0)
        half = np.where(scale > 0.0, half, 1.0)
        return mean + 2.0 * scale * np.cos(np.arccos(half) / 3.0)
    return np.linalg.eigvalsh(np.moveaxis(A, -1, 0))[:, -1]


def condition_spd(A: np.ndarray, A_inv: np.ndarray) -> np.ndarray:
    """2-norm condition number (N) of symmetric positive semi-definite A (m×m×N) from A and its
    inverse ``A_inv`` (:func:`inverse_spd`): λ_max(A) λ_max(A⁻¹); inf where A⁻¹ is not finite
    (A not positive definite). λ_min(A) = 1/λ_max(A⁻¹) keeps the relative accuracy of A⁻¹."""
    N = A.shape[-1]
    with np.errstate(invalid="ignore", over="ignore"):
        largest = largest_eigenvalue_sym(np.concatenate((A, A_inv), axis=-1))
        condition = largest[:N] * largest[N:]
    return np.where(np.isfinite(condition), np.maximum(condition, 1.0), math.inf)
