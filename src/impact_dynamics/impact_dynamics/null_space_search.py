"""The local search of the n-joint planner on the self-motion S(p) of a contact point p.

The numerics behind :class:`.null_space.NullSpacePlanner` (paper Section 4.3): for one request
the criterion is a function ``score`` of configurations θ (N×n [rad] → N values, larger is
better, −inf where invalid), maximised over S(p) = {θ : tip(θ) = p, θ within the joint limits}:

- :func:`project`: damped least-squares inverse kinematics onto p, Jᵀ (J Jᵀ + λ² I)⁻¹ e per step
  (:func:`dls_step`), joints that would leave their limits frozen for the step;
- :meth:`NullSpaceSearch.tangent_gradient`: the forward-difference gradient projected onto the
  null space of J and of the active joint limits;
- :meth:`NullSpaceSearch.ascend`: projected-gradient ascent with Barzilai–Borwein steps, each
  trial brought back onto S(p);
- :meth:`NullSpaceSearch.polish`: sequential quadratic programming (scipy's SLSQP) with the
  constraint tip(θ) = p and its analytic Jacobian;
- :meth:`NullSpaceSearch.free_joint_grid`: a grid over each joint that does not move the tip;
- :func:`diverse_best`: the best rows of a batch that are mutually apart in joint space.

Pure and thread-safe: H, J and the tip come from :class:`.serial_chain.SerialChain` in numpy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .serial_chain import SerialChain

#: Grid values of a joint that does not move the tip (:meth:`NullSpaceSearch.free_joint_grid`).
FREE_JOINT_SAMPLES = 72
#: Iteration limit of one polish.
POLISH_ITERATIONS = 40
#: Tip error [m] accepted as "on the contact point".
TIP_TOLERANCE = 1e-9
#: Damping λ² [m²] of the least-squares inverse kinematics.
IK_DAMPING = 1e-8
#: Largest joint step of one inverse-kinematics iteration [rad].
IK_MAX_STEP = 0.5
#: Forward-difference step along the null space [rad].
GRADIENT_STEP = 1e-6
#: First and smallest ascent step [rad].
INITIAL_STEP = 0.2
MIN_STEP = 1e-7
#: End points closer than this (Euclidean, joint space [rad]) are one local optimum.
DISTINCT_OPTIMUM = 0.1


def project(
    chain: SerialChain,
    q: np.ndarray,
    point: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    iterations: int = 40,
) -> tuple[np.ndarray, np.ndarray]:
    """Damped least-squares inverse kinematics of every row of q (N×n) onto ``point``.

    Joints that a step would take past a limit are frozen for that step (their Jacobian
    column zeroed) and the step recomputed; the result is always inside the limits.

    Args:
        chain: the arm; q: N×n start configurations [rad]; point: the tip's target (m) [m];
        lower, upper: joint limits [rad]; iterations: at most this many steps.

    Returns:
        the configurations (N×n) [rad] and their tip errors |tip − p| (N) [m].
    """
    q = np.clip(np.array(q, dtype=float), lower, upper)
    eye = IK_DAMPING * np.eye(len(chain.task_axes))
    err = np.full(q.shape[0], np.inf)
    rows = np.arange(q.shape[0])  # the rows still moving: converged ones stop
    for _ in range(iterations):
        qa = q[rows]
        tip, J = chain.tip_and_jacobian(qa)
        e = point - tip
        err[rows] = np.linalg.norm(e, axis=1)
        active = err[rows] > 0.1 * TIP_TOLERANCE
        rows, qa, J, e = rows[active], qa[active], J[active], e[active]
        if rows.size == 0:
            break
        step = dls_step(J, e, eye)
        out = ((qa + step) < lower) | ((qa + step) > upper)
        if np.any(out):
            step = np.where(
                np.any(out, axis=1)[:, None], dls_step(J * ~out[:, None, :], e, eye), step
            )
        largest = np.max(np.abs(step), axis=1)
        step *= np.minimum(1.0, IK_MAX_STEP / np.maximum(largest, 1e-300))[:, None]
        q[rows] = np.clip(qa + step, lower, upper)
    else:
        if rows.size:
            tip, _ = chain.tip_and_jacobian(q[rows])
            err[rows] = np.linalg.norm(point - tip, axis=1)
    return q, err


def diverse_best(q: np.ndarray, f: np.ndarray, count: int, spacing: float = 0.0) -> np.ndarray:
    """Indices of up to ``count`` best rows of q, each farther than ``spacing`` (default
    DISTINCT_OPTIMUM) [rad] from the ones picked before it (best first)."""
    spacing = spacing or DISTINCT_OPTIMUM
    picked: list[int] = []
    for i in np.argsort(-f):
        if all(np.linalg.norm(q[i] - q[j]) > spacing for j in picked):
            picked.append(int(i))
            if len(picked) == count:
                break
    return np.asarray(picked)


def dls_step(J: np.ndarray, e: np.ndarray, damping: np.ndarray) -> np.ndarray:
    """Jᵀ (J Jᵀ + λ² I)⁻¹ e for each row: N×n [rad]."""
    JJt = J @ np.swapaxes(J, 1, 2) + damping
    y = np.linalg.solve(JJt, e[..., None])[..., 0]
    return np.einsum("nmi,nm->ni", J, y)


@dataclass(frozen=True)
class NullSpaceSearch:
    """The local search on S(p) for one request.

    Attributes:
        chain: batched tip, H and J of the arm.
        point: the contact point p (m values) [m].
        lower, upper: joint limits of the search [rad].
        score: the criterion of each row of a configuration batch, larger is better, −inf
            where invalid (the planner's :meth:`.NullSpacePlanner.score` for this request).
    """

    chain: SerialChain
    point: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    score: Callable[[np.ndarray], np.ndarray]

    def project(self, q: np.ndarray, iterations: int = 40) -> tuple[np.ndarray, np.ndarray]:
        """:func:`project` of the rows of q onto :attr:`point`."""
        return project(self.chain, q, self.point, self.lower, self.upper, iterations)

    def tangent_gradient(
        self, q: np.ndarray, f: np.ndarray, J: np.ndarray
    ) -> np.ndarray:
        """The criterion's gradient projected onto the feasible directions of the self-motion.

        Forward differences along every joint (backwards at an upper limit) give the joint-space
        gradient g; it is projected onto the null space of J and of the joints that sit on a
        limit with g pushing them out of it (the active set), by the SVD of the stacked rows.

        Returns:
            K×n [criterion unit/rad]; zero where no feasible direction improves.
        """
        K, n = q.shape
        lower, upper = self.lower, self.upper
        h = np.where(q + GRADIENT_STEP <= upper, GRADIENT_STEP, -GRADIENT_STEP)  # K×n
        probes = q[:, None, :] + np.eye(n)[None] * h[:, None, :]
        fp = self.score(probes.reshape(-1, n)).reshape(K, n)
        with np.errstate(invalid="ignore"):
            g = (fp - f[:, None]) / h
        g = np.where(np.isfinite(g), g, 0.0)
        span = upper - lower
        active = ((q >= upper - 1e-9 * span) & (g > 0)) | ((q <= lower + 1e-9 * span) & (g < 0))
        A = np.concatenate((J, np.eye(n)[None] * active[:, :, None]), axis=1)  # K×(m+n)×n
        _, sv, Vt = np.linalg.svd(A, full_matrices=True)
        rank = np.sum(sv > 1e-9 * np.maximum(sv[:, :1], 1e-300), axis=1)  # K
        null = np.arange(n)[None, :] >= rank[:, None]  # rows of Vt spanning the null space
        coefficients = np.einsum("kin,kn->ki", Vt, g) * null
        return np.einsum("ki,kin->kn", coefficients, Vt)

    def free_joint_grid(self, q: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Search each joint that does not move the tip over its whole range, on a grid.

        A joint whose axis passes through the tip (its Jacobian column is zero: the Panda's
        joint 7 carries the TCP on its axis) changes only the orientation of the bodies after
        it; the criterion's profile along it is nearly flat and has several local optima, which
        a local ascent does not leave. For each such joint of each configuration,
        :data:`FREE_JOINT_SAMPLES` values across its limits are evaluated in one batch and the
        best kept (the tip does not move).
        """
        _, J = self.chain.tip_and_jacobian(q)
        column = np.linalg.norm(J, axis=1)  # K×n
        free = column <= 1e-9 * np.maximum(column.max(axis=1, keepdims=True), 1e-300)
        if not np.any(free):
            return q, f
        q, f = q.copy(), f.copy()
        lower, upper = self.lower, self.upper
        for j in np.flatnonzero(np.any(free, axis=0)):
            rows = np.flatnonzero(free[:, j])
            grid = np.linspace(lower[j], upper[j], FREE_JOINT_SAMPLES)
            trial = np.repeat(q[rows], grid.size, axis=0)
            trial[:, j] = np.tile(grid, rows.size)
            scores = self.score(trial).reshape(rows.size, grid.size)
            best = np.argmax(scores, axis=1)
            value = scores[np.arange(rows.size), best]
            better = value > f[rows]
            q[rows[better], j] = grid[best[better]]
            f[rows[better]] = value[better]
        return q, f

    def polish(self, q: np.ndarray, f: float) -> tuple[np.ndarray, float]:
        """Sequential quadratic programming (scipy's SLSQP) from q: max f s.t. tip(θ) = p, the
        joint limits as bounds; the gradient by forward differences in one batch, the
        constraint's Jacobian analytic. The result is kept only when it is on the point and
        better than q."""
        from scipy.optimize import minimize

        n = q.size
        lower, upper = self.lower, self.upper
        eye = np.eye(n)

        def objective(x: np.ndarray) -> tuple[float, np.ndarray]:
            x = np.clip(x, lower, upper)
            h = np.where(x + GRADIENT_STEP <= upper, GRADIENT_STEP, -GRADIENT_STEP)
            values = self.score(np.vstack((x, x + eye * h)))
            if not np.all(np.isfinite(values)):
                return 1e30, np.zeros(n)
            return -float(values[0]), -(values[1:] - values[0]) / h

        def residual(x: np.ndarray) -> np.ndarray:
            return self.chain.tip_and_jacobian(x[None])[0][0] - self.point

        def residual_jacobian(x: np.ndarray) -> np.ndarray:
            return self.chain.tip_and_jacobian(x[None])[1][0]

        result = minimize(
            objective,
            q,
            jac=True,
            method="SLSQP",
            bounds=list(zip(lower, upper, strict=True)),
            constraints=[{"type": "eq", "fun": residual, "jac": residual_jacobian}],
            options={"maxiter": POLISH_ITERATIONS, "ftol": 1e-12},
        )
        x, err = self.project(np.clip(result.x, lower, upper)[None])
        fx = self.score(x)[0]
        if err[0] <= TIP_TOLERANCE and fx > f:
            return x[0], float(fx)
        return q, f

    def ascend(
        self, q: np.ndarray, f: np.ndarray, iterations: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Projected gradient ascent of every row of q inside the self-motion (see module).

        Steps are Barzilai–Borwein lengths α = |sᵀs / sᵀy| on the tangent gradient G (s, y the
        last changes of θ and G), at most ``INITIAL_STEP`` rad, halved while a trial does not
        improve; a start whose step falls below ``MIN_STEP`` has converged.
        """
        K = q.shape[0]
        alpha = np.full(K, INITIAL_STEP)
        prev_q = np.full_like(q, np.nan)
        prev_G = np.full_like(q, np.nan)
        done = np.zeros(K, dtype=bool)
        for _ in range(iterations):
            idx = np.flatnonzero(~done)
            if idx.size == 0:
                break
            ql = q[idx]
            _, J = self.chain.tip_and_jacobian(ql)
            G = self.tangent_gradient(ql, f[idx], J)
            norm = np.linalg.norm(G, axis=1)
            s_vec, y_vec = ql - prev_q[idx], G - prev_G[idx]
            sy = np.einsum("kn,kn->k", s_vec, y_vec)
            ss = np.einsum("kn,kn->k", s_vec, s_vec)
            with np.errstate(invalid="ignore", divide="ignore"):
                bb = np.abs(ss / sy)
            a = np.where(np.isfinite(bb) & (bb > 0), bb, alpha[idx] / np.maximum(norm, 1e-300))
            a = np.minimum(a, INITIAL_STEP / np.maximum(norm, 1e-300))  # |step| ≤ INITIAL_STEP
            prev_q[idx], prev_G[idx] = ql, G
            trial, err = self.project(ql + a[:, None] * G, iterations=10)
            ft = self.score(trial)
            better = (err <= TIP_TOLERANCE) & (ft > f[idx])
            q[idx[better]] = trial[better]
            f[idx[better]] = ft[better]
            length = a * norm
            alpha[idx] = np.where(better, length, 0.5 * length)
            done[idx] = (norm <= 1e-12) | (~better & (0.5 * length < MIN_STEP))
            # a refused trial: the next iteration starts from the same θ with half the length
            prev_q[idx[~better]] = np.nan
        return q, f
