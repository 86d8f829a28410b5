"""The least-penetration configuration on a searched self-motion, by the sampled linear model.

The many-start search (:mod:`.null_space`) ranks its thousands of configurations by the
1-D model's peak (eq. 35): the sampled linear model (:mod:`.sampled_impact`, the torque held
over each control period, null motion and sliding kept) costs ~0.2 ms per configuration in a
batch, too much for the whole search but not for one neighbourhood. :func:`refine_on_linear_model`
starts from the search's answer and walks the self-motion with a pattern search on the linear
model's peak: each round tries a step of ± ``step`` along each direction of an orthonormal
null-space basis of J (2r candidates, brought back onto the contact point by the inverse
kinematics; a joint on its limit is held, so the moves slide along the limit), moves to the
best when it lowers the peak, and halves the step when none does, down to
:data:`FINAL_STEP` [rad]. The traced self-motion of the paper's arm already minimises the
linear model's peak over its grid, so this is the searched self-motion's equivalent.
"""

from __future__ import annotations

import numpy as np

from ..linear.sampled_simulation import peak_penetration_sampled_batch
from ..measures.indices import ImpactConditions
from ..model.serial_chain import SerialChain
from .contact_configuration import null_space_basis
from .null_space_search import TIP_TOLERANCE, project

#: First step of the pattern search and the step at which it stops [rad].
INITIAL_STEP = 0.05
FINAL_STEP = 5e-4
#: Most rounds of one refinement.
MAX_ROUNDS = 40


def linear_peaks(
    chain: SerialChain,
    q: np.ndarray,
    u: np.ndarray,
    kd: np.ndarray,
    conditions: ImpactConditions,
    *,
    h2: float,
    control_period: float,
) -> np.ndarray:
    """The sampled linear model's peak penetration [m] at each row of q (N×n) [rad] for a
    net-only approach (NaN where singular or without a peak)."""
    H, _, J = chain.dynamics(np.atleast_2d(q))
    return peak_penetration_sampled_batch(
        H,
        J,
        u,
        kd,
        h1=conditions.h1,
        h2=h2,
        wall_stiffness=conditions.wall_stiffness,
        approach_speed=conditions.approach_speed,
        period=control_period,
    )


def refine_on_linear_model(
    chain: SerialChain,
    q: np.ndarray,
    point: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
    u: np.ndarray,
    kd: np.ndarray,
    conditions: ImpactConditions,
    *,
    h2: float,
    control_period: float,
) -> tuple[np.ndarray, float]:
    """The configuration near q (on the self-motion of ``point``, inside ``limits``) whose
    linear-model peak is least, and that peak [m] (see the module)."""
    peaks = {"h2": h2, "control_period": control_period}
    best = np.asarray(q, dtype=float).copy()
    value = float(linear_peaks(chain, best, u, kd, conditions, **peaks)[0])
    step = INITIAL_STEP
    for _ in range(MAX_ROUNDS):
        if step < FINAL_STEP or not np.isfinite(value):
            break
        _, _, J = chain.dynamics(best[None])
        # the joints on a limit are held: their rows join J (the moves slide along the face)
        held = np.flatnonzero((best <= limits[0] + 1e-9) | (best >= limits[1] - 1e-9))
        basis = null_space_basis(np.vstack((J[0], np.eye(best.size)[held])))
        if step < 4 * FINAL_STEP and held.size:  # near the end: also try leaving the face
            basis = np.hstack((basis, null_space_basis(J[0])))
        if basis.shape[1] == 0:
            break
        trials = np.vstack([best + sign * step * basis.T for sign in (-1.0, 1.0)])
        moved, err = project(chain, trials, point, *limits)
        moved = moved[err <= TIP_TOLERANCE]
        if moved.shape[0] == 0:
            step *= 0.5
            continue
        values = linear_peaks(chain, moved, u, kd, conditions, **peaks)
        values = np.where(np.isfinite(values), values, np.inf)
        k = int(np.argmin(values))
        if values[k] < value:
            best, value = moved[k], float(values[k])
        else:
            step *= 0.5
    return best, value
