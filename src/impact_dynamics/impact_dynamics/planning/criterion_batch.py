"""The n-joint planner's criterion on batches of configurations: signed values and gradients.

A criterion of :data:`.criteria.CRITERIA` is signed so that larger is better and is −inf
where a configuration is invalid: cond(J H⁻¹ Jᵀ) above the planner's ``max_condition``, a
value that is not finite, and (for :func:`signed_criterion`) outside the search's joint
limits. H, J and the tip come from :meth:`.serial_chain.SerialChain.state_t`, the indices
from :class:`.task_batch.TaskBatch`, the gradient from :func:`.task_gradient.criterion_gradient`,
:data:`.null_space_search.BLOCK` configurations at a time. Pure: nothing is cached between
calls.
"""

from __future__ import annotations

import numpy as np

from ..measures.indices import ImpactConditions
from ..measures.task_batch import TaskBatch
from ..model.serial_chain import ChainState, SerialChain
from .criteria import CRITERIA
from .null_space_search import in_blocks
from .task_gradient import criterion_gradient


def _task(
    chain: SerialChain, x: np.ndarray, u: np.ndarray, kd: np.ndarray
) -> tuple[TaskBatch, ChainState]:
    state = chain.state_t(x.T)
    rows = list(chain.task_axes)
    return TaskBatch(state.H, state.J[rows], u, kd), state


def _args(conditions: ImpactConditions) -> tuple[float, float, float]:
    return conditions.h1, conditions.wall_stiffness, conditions.approach_speed


def signed_criterion(
    chain: SerialChain,
    q: np.ndarray,
    u: np.ndarray,
    kd: np.ndarray,
    criterion: str,
    conditions: ImpactConditions,
    max_condition: float,
    limits: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """The signed criterion (N) of configurations q (N×n) [rad] along the unit impact direction
    u, for K_D's diagonal kd [N m s/rad]; −inf where invalid (see the module; ``limits`` the
    lower and upper joint limits [rad])."""
    lower, upper = limits
    chosen, args = CRITERIA[criterion].bind(conditions), _args(conditions)

    def block(x: np.ndarray) -> np.ndarray:
        task, _ = _task(chain, x, u, kd)
        value = chosen.value(task, *args)
        inside = np.all((x >= lower) & (x <= upper), axis=1)
        valid = inside & (task.condition <= max_condition) & np.isfinite(value)
        return np.where(valid, chosen.sense * value, -np.inf)

    return in_blocks(block, np.asarray(q, dtype=float))


def signed_criterion_and_gradient(
    chain: SerialChain,
    q: np.ndarray,
    u: np.ndarray,
    kd: np.ndarray,
    criterion: str,
    conditions: ImpactConditions,
    max_condition: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`signed_criterion` of q (K×n) [rad] without the joint-limit test, its gradient
    (K×n) [criterion unit/rad] (zero where invalid), J (K×m×n) [m/rad] and the tip (K×m) [m]."""
    chosen, args = CRITERIA[criterion].bind(conditions), _args(conditions)
    sign = chosen.sense
    rows = list(chain.task_axes)

    def block(x: np.ndarray) -> np.ndarray:
        task, state = _task(chain, x, u, kd)
        value = chosen.value(task, *args)
        valid = (task.condition <= max_condition) & np.isfinite(value)
        grad = criterion_gradient(chain, state, task, chosen, *args)
        grad = np.where(valid & np.all(np.isfinite(grad), axis=0), sign * grad, 0.0)
        f = np.where(valid, sign * value, -np.inf)
        return np.concatenate((f[None], grad, task.J.reshape(-1, x.shape[0]), state.tip[rows])).T

    out = in_blocks(block, np.asarray(q, dtype=float))
    n, m = chain.n, len(rows)
    J = out[:, n + 1 : n + 1 + m * n].reshape(-1, m, n)
    return out[:, 0], out[:, 1 : n + 1], J, out[:, n + 1 + m * n :]
