"""The least-penetration configuration on a searched self-motion, by the sampled linear model.

The many-start search (:mod:`.null_space`) ranks its thousands of configurations by the
1-D model's peak (eq. 35): the sampled linear model (:mod:`.sampled_impact`, the torque held
over each control period, null motion and sliding kept) costs ~0.2 ms per configuration in a
batch, too much for the whole search but not for one neighbourhood (:class:`SampledModel`).
:func:`refine_on_linear_model` starts from the search's answer and walks the self-motion with
a pattern search on the linear model's peak: each round tries a step of ± ``step`` along each
direction of an orthonormal null-space basis of J (2r candidates, brought back onto the
contact point by the inverse kinematics; a joint on its limit is held, so the moves slide
along the limit), moves to the best when it lowers the peak, and halves the step when none
does, down to :data:`FINAL_STEP` [rad]. The traced self-motion of the paper's arm already
minimises the linear model's peak over its grid, so this is the searched self-motion's
equivalent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..linear.sampled_simulation import BatchGate, peak_penetration_sampled_batch
from ..measures.indices import ImpactConditions
from ..model.serial_chain import SerialChain
from .contact_configuration import null_space_basis
from .null_space_search import TIP_TOLERANCE, project

if TYPE_CHECKING:
    from ..model.arm import ArmModel
    from .planner import ImpactPlanner

#: First step of the pattern search and the step at which it stops [rad].
INITIAL_STEP = 0.05
FINAL_STEP = 5e-4
#: Most rounds of one refinement.
MAX_ROUNDS = 40


@dataclass(frozen=True)
class SampledModel:
    """The sampled linear model of one request's impacts: the arm's ``chain`` approaching
    along the unit wall normal ``u`` with the controller's gains ``kd`` [N·m·s/rad], the
    impact's ``conditions`` (h1, K_e [N/m], the approach speed [m/s], the gate and the torque
    limits), the null damping scale ``h2`` (eq. 19) and ``control_period`` [s]; ``arm`` gives
    the gravity the controller holds compensated (None: no gravity)."""

    chain: SerialChain
    u: np.ndarray
    kd: np.ndarray
    conditions: ImpactConditions
    h2: float
    control_period: float
    arm: ArmModel | None = None

    @classmethod
    def of(
        cls,
        planner: ImpactPlanner,
        u: np.ndarray,
        conditions: ImpactConditions,
        h2: float,
        control_period: float,
    ) -> SampledModel:
        """The model of a request to ``planner`` (its chain, gains and arm)."""
        kd = np.asarray(planner.kd)
        return cls(planner.chain, u, kd, conditions, h2, control_period, planner.arm)

    def peaks(self, q: np.ndarray) -> np.ndarray:
        """The peak penetration [m] at each row of q (N×n) [rad] for a net-only approach
        (NaN where singular or without a peak)."""
        q = np.atleast_2d(q)
        H, _, J = self.chain.dynamics(q)
        gravity = None if self.arm is None else self.arm.gravity_torques(q)
        return peak_penetration_sampled_batch(
            H,
            J,
            self.u,
            self.kd,
            h1=self.conditions.h1,
            h2=self.h2,
            wall_stiffness=self.conditions.wall_stiffness,
            approach_speed=self.conditions.approach_speed,
            period=self.control_period,
            gate=BatchGate.for_conditions(self.conditions, gravity),
        )

    def refine(
        self, q: np.ndarray, point: np.ndarray, limits: tuple[np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, float]:
        """The configuration near q (on the self-motion of ``point``, inside ``limits``) whose
        peak is least, and that peak [m] (the pattern search of the module)."""
        return refine_on_linear_model(self, q, point, limits)


def refine_on_linear_model(
    model: SampledModel,
    q: np.ndarray,
    point: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, float]:
    """The configuration near q (on the self-motion of ``point`` [m], inside ``limits``
    [rad]) whose ``model`` peak is least, and that peak [m] (see the module)."""
    chain = model.chain
    best = np.asarray(q, dtype=float).copy()
    value = float(model.peaks(best)[0])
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
        values = model.peaks(moved)
        values = np.where(np.isfinite(values), values, np.inf)
        k = int(np.argmin(values))
        if values[k] < value:
            best, value = moved[k], float(values[k])
        else:
            step *= 0.5
    return best, value
