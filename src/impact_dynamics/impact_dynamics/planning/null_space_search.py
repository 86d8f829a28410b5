"""The local search of the n-joint planner on the self-motion S(p) of a contact point p.

The numerics behind the searched mechanism, :mod:`.null_space` (paper Section 4.3): for one request
the criterion is a function ``score`` of configurations θ (N×n [rad] → N values, larger is
better, −inf where invalid), maximised over S(p) = {θ : tip(θ) = p, θ within the joint limits}:

- :func:`project`: damped least-squares inverse kinematics onto p, Jᵀ (J Jᵀ + λ² I)⁻¹ e per step
  (:func:`dls_step_t`), joints that would leave their limits frozen for the step;
- :meth:`NullSpaceSearch.ascend`: the local ascents of :mod:`.ascent` (quasi-Newton for many
  rows, Newton for few) in stages that keep fewer and fewer of the best distinct rows;
- :meth:`NullSpaceSearch.polished`: Newton steps of few rows, more for the best of them;
- :meth:`NullSpaceSearch.flipped`: the second solutions of a spherical shoulder
  (:attr:`.serial_chain.SerialChain.flips`), the same tip with other upper links;
- :meth:`NullSpaceSearch.free_joint_grid`: a grid over each joint that does not move the tip;
- :func:`diverse_best`: the best rows of a batch that are mutually apart in joint space.

Pure and thread-safe: H, J and the tip come from :class:`.serial_chain.SerialChain` in numpy,
in blocks of at most :data:`BLOCK` configurations (temporaries of a few hundred kB stay in the
allocator's heap and the CPU caches; larger ones cost page faults on every call).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..measures.batch_linalg import solve_spd
from ..model.serial_chain import SerialChain
from .ascent import Newton, QuasiNewton

#: Grid values of a joint that does not move the tip (:meth:`NullSpaceSearch.free_joint_grid`).
FREE_JOINT_SAMPLES = 24
#: Tip error [m] accepted as "on the contact point".
TIP_TOLERANCE = 1e-9
#: Damping λ² [m²] of the least-squares inverse kinematics.
IK_DAMPING = 1e-8
#: Largest joint step of one inverse-kinematics iteration [rad].
IK_MAX_STEP = 2.0
#: Inverse-kinematics iterations from a start, and back onto S(p) after an ascent step.
IK_ITERATIONS = 12
RETRACT_ITERATIONS = 3
#: End points closer than this (Euclidean, joint space [rad]) are one local optimum.
DISTINCT_OPTIMUM = 0.1
#: Configurations per numpy pass.
BLOCK = 256


def in_blocks(function: Callable[[np.ndarray], np.ndarray], q: np.ndarray) -> np.ndarray:
    """``function`` of the rows of q (N×n), evaluated :data:`BLOCK` rows at a time."""
    if q.shape[0] <= BLOCK:
        return function(q)
    return np.concatenate([function(q[i : i + BLOCK]) for i in range(0, q.shape[0], BLOCK)])


def project(
    chain: SerialChain,
    q: np.ndarray,
    point: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    iterations: int = IK_ITERATIONS,
    final_check: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Damped least-squares inverse kinematics of every row of q (N×n) onto ``point``.

    Joints that a step would take past a limit are frozen for that step (their Jacobian
    column zeroed) and the step recomputed; the result is always inside the limits. Rows
    within TIP_TOLERANCE / 10 of the point stop.

    Args:
        chain: the arm; q: N×n start configurations [rad]; point: the tip's target (m) [m];
        lower, upper: joint limits [rad]; iterations: at most this many steps.
        final_check: measure the tip error after the last step (else the rows that took it
            report NaN: the caller measures it with its next evaluation).

    Returns:
        the configurations (N×n) [rad] and their tip errors |tip − p| (N) [m].
    """
    point = np.asarray(point, dtype=float)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    q = np.clip(np.array(q, dtype=float), lower, upper)
    err = np.empty(q.shape[0])
    for i in range(0, q.shape[0], BLOCK):
        block = slice(i, i + BLOCK)
        q[block], err[block] = _project_block(
            chain, q[block], point, lower, upper, iterations, final_check
        )
    return q, err


def _project_block(
    chain: SerialChain,
    q: np.ndarray,
    point: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    iterations: int,
    final_check: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`project` of at most BLOCK rows, batched along the last axis."""
    q_t = np.ascontiguousarray(q.T)  # n×K
    lo, hi = lower[:, None], upper[:, None]
    target = point[:, None]
    err = np.full(q_t.shape[1], np.inf)
    cols = np.arange(q_t.shape[1])  # the rows still moving: converged ones stop
    for _ in range(iterations):
        qa = q_t[:, cols]
        tip, J = chain.tip_and_jacobian_t(qa)
        e = target - tip
        norm = np.sqrt(np.einsum("ak,ak->k", e, e))
        err[cols] = norm
        moving = norm > 0.1 * TIP_TOLERANCE
        if not np.all(moving):
            cols, qa, J, e = cols[moving], qa[:, moving], J[:, :, moving], e[:, moving]
            if cols.size == 0:
                break
        step = dls_step_t(J, e)
        out = ((qa + step) < lo) | ((qa + step) > hi)
        blocked = np.any(out, axis=0)
        if np.any(blocked):
            frozen = J[:, :, blocked] * ~out[None, :, blocked]
            step[:, blocked] = dls_step_t(frozen, e[:, blocked])
        largest = np.max(np.abs(step), axis=0)
        step *= np.minimum(1.0, IK_MAX_STEP / np.maximum(largest, 1e-300))
        q_t[:, cols] = np.clip(qa + step, lo, hi)
    else:
        if cols.size and final_check:
            tip, _ = chain.tip_and_jacobian_t(q_t[:, cols])
            err[cols] = np.linalg.norm(target - tip, axis=0)
        else:
            err[cols] = np.nan
    return q_t.T, err


def dls_step_t(J: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Jᵀ (J Jᵀ + λ² I)⁻¹ e for J (m×n×K) [m/rad] and e (m×K) [m]: n×K [rad]."""
    JJt = np.einsum("aik,bik->abk", J, J)
    for a in range(JJt.shape[0]):
        JJt[a, a] += IK_DAMPING
    return np.einsum("aik,ak->ik", J, solve_spd(JJt, e))


def diverse_best(q: np.ndarray, f: np.ndarray, count: int, spacing: float = 0.0) -> np.ndarray:
    """Indices of up to ``count`` best rows of q with f finite, each farther than ``spacing``
    (default DISTINCT_OPTIMUM) [rad] from the ones picked before it (best first)."""
    spacing = spacing or DISTINCT_OPTIMUM
    order = np.argsort(-f, kind="stable")
    order = order[np.isfinite(f[order])]
    x = q[order]
    square = np.einsum("kn,kn->k", x, x)
    near = square[:, None] + square[None, :] - 2.0 * np.einsum("kn,jn->kj", x, x)
    near = near <= spacing * spacing
    if not np.any(np.triu(near, 1)):  # all apart: the best count
        return order[:count]
    alive = np.ones(order.size, dtype=bool)
    picked: list[int] = []
    for i in range(order.size):
        if alive[i]:
            picked.append(i)
            if len(picked) == count:
                break
            alive &= ~near[i]
    return order[np.asarray(picked, dtype=int)]


@dataclass(frozen=True)
class NullSpaceSearch:
    """The local search on S(p) for one request.

    Attributes:
        chain: batched tip, H and J of the arm.
        point: the contact point p (m values) [m].
        lower, upper: joint limits of the search [rad].
        score: the criterion of each row of a configuration batch, larger is better, −inf
            where invalid (:func:`.chain_search.score` for this request).
        gradient: the same criterion (K), its joint-space gradient (K×n) [criterion unit/rad],
            the tip Jacobian (K×m×n) [m/rad] and the tip (K×m) [m] of each row of a batch
            (K×n) [rad].
    """

    chain: SerialChain
    point: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    score: Callable[[np.ndarray], np.ndarray]
    gradient: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
    #: Tip error accepted on S(p) [m], and inverse-kinematics steps back onto it after a step.
    tolerance: ClassVar[float] = TIP_TOLERANCE
    retract_iterations: ClassVar[int] = RETRACT_ITERATIONS

    def project(
        self, q: np.ndarray, iterations: int = IK_ITERATIONS, final_check: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """:func:`project` of the rows of q onto :attr:`point`."""
        return project(
            self.chain, q, self.point, self.lower, self.upper, iterations, final_check
        )

    def flipped(self, q: np.ndarray) -> np.ndarray:
        """The rows of q (on S(p)) with each of the chain's :attr:`.SerialChain.flips` applied:
        (θᵢ ± π, −θᵢ₊₁, θᵢ₊₂ ± π), the shifts by π taken towards the middle of the range;
        a row the flip takes past a limit is clipped into it and brought back onto S(p).
        Only the rows on S(p) are returned (K'×n), distinct optima of their own."""
        rows = []
        middle = 0.5 * (self.lower + self.upper)
        for i in self.chain.flips:
            x = q.copy()
            for j in (i, i + 2):
                x[:, j] += np.where(x[:, j] < middle[j], np.pi, -np.pi)
            x[:, i + 1] *= -1.0
            rows.append(x)
        if not rows:
            return np.empty((0, q.shape[1]))
        x = np.concatenate(rows)
        inside = np.all((x >= self.lower) & (x <= self.upper), axis=1)
        moved, err = self.project(x[~inside])
        return np.concatenate((x[inside], moved[err <= self.tolerance]))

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
        for j in np.flatnonzero(np.any(free, axis=0)):
            rows = np.flatnonzero(free[:, j])
            grid = np.linspace(self.lower[j], self.upper[j], FREE_JOINT_SAMPLES)
            trial = np.repeat(q[rows], grid.size, axis=0)
            trial[:, j] = np.tile(grid, rows.size)
            scores = in_blocks(self.score, trial).reshape(rows.size, grid.size)
            best = np.argmax(scores, axis=1)
            value = scores[np.arange(rows.size), best]
            better = value > f[rows]
            q[rows[better], j] = grid[best[better]]
            f[rows[better]] = value[better]
        return q, f

    def ascend(
        self, q: np.ndarray, stages: Sequence[tuple[int, int, str]]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Local ascent of the rows of q (on S(p)) in stages (:mod:`.ascent`).

        Each stage (count, iterations, method) first keeps the ``count`` best distinct rows
        (:func:`diverse_best`), then runs up to ``iterations`` steps of ``method``
        ("quasi-newton" or "newton") on those not converged.

        Returns:
            the rows kept by the last stage (best first) and their criterion.
        """
        methods = {"quasi-newton": QuasiNewton, "newton": Newton}
        state: QuasiNewton | Newton | None = None
        for count, iterations, method in stages:
            kind = methods[method]
            if state is None:
                state = kind.start(self, np.array(q, dtype=float))
                state = state.keep(diverse_best(state.q, state.f, count))
            else:
                keep = diverse_best(state.q, state.f, count)
                if isinstance(state, kind):
                    state = state.keep(keep)
                else:
                    state = kind.start(self, state.q[keep])
            for _ in range(iterations):
                if not state.step(self):
                    break
        assert state is not None
        order = np.argsort(-state.f, kind="stable")
        return state.q[order], state.f[order]

    def newton(self, q: np.ndarray, iterations: int) -> Newton:
        """Up to ``iterations`` Newton steps of every row of q (on S(p)): the ascent's state
        (the first part of :meth:`polished`)."""
        state = Newton.start(self, np.array(q, dtype=float))
        for _ in range(iterations):
            if not state.step(self):
                break
        return state

    def polished(
        self, q: np.ndarray, iterations: int, continued: int = 0, *, start: Newton | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Up to ``iterations`` Newton steps of every row of q (on S(p)), then up to
        ``iterations`` more for those of the ``continued`` best distinct rows
        (:func:`diverse_best`) not converged yet; the rows (best first) and their criterion.
        ``start``: :meth:`newton` of these q and ``iterations``, when the caller has it (it is
        not changed).

        On a narrow ridge near a singular configuration the steps, halved when refused, need
        more than the first ``iterations`` to climb along it; the rows already converged cost
        nothing more.
        """
        if start is None:
            state = self.newton(q, iterations)
        else:
            state = start.keep(np.arange(start.q.shape[0]))  # a copy to go on from
        top = diverse_best(state.q, state.f, continued) if continued else np.empty(0, int)
        top = top[~state.done[top]]
        if top.size:
            rows = state.keep(top)
            for _ in range(iterations):
                if not rows.step(self):
                    break
            state.q[top], state.f[top] = rows.q, rows.f
        order = np.argsort(-state.f, kind="stable")
        return state.q[order], state.f[order]
