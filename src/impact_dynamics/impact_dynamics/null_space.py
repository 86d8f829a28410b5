"""The impact planner for any serial arm: the best configuration on the self-motion of a point.

For a contact point p the self-motion set S(p) = {θ : tip(θ) = p, θ within the joint limits}
has n − m dimensions (m = 3 for a spatial arm, 2 for a planar one; 4 for the Panda, 2 for the
planar 4R). On it the planner maximises one criterion (paper Section 4.3, eqs. 33–37; the
names of :data:`.plan_request.CRITERIA`, smaller-is-better ones negated):

1. **many starts**: ``starts`` scrambled-Sobol configurations inside the limits, plus the
   arm's nominal configuration when given, are brought onto S(p) by damped least-squares
   inverse kinematics, batched over the starts (joints that a step would take past a limit
   are frozen for that step), and scored;
2. **seeds**: the ``refine`` best of them at least :data:`SEED_SPACING` rad apart; a joint that
   does not move the tip (its axis passes through it, as the Panda's joint 7) is searched over
   its whole range on a grid first (:meth:`.NullSpaceSearch.free_joint_grid`);
3. **ascent along the null space**: ``iterations`` projected-gradient steps (forward
   differences, projected onto the null space of J and of the joints held at a limit;
   Barzilai–Borwein step lengths; each step brought back onto S(p) by the inverse
   kinematics and kept only when it improves);
4. **polish**: the ``polish`` best distinct results are refined by sequential quadratic
   programming (scipy's SLSQP: equality constraint tip(θ) = p with its analytic Jacobian, the
   joint limits as bounds) to a local optimum;
5. **distinct local optima**: the end points, merged when closer than
   :data:`DISTINCT_OPTIMUM` rad, are the local optima found; the best is the answer, its
   indices recomputed with the single-configuration functions
   (:func:`.task_indices.impact_indices`) on Pinocchio's H and J.

This module is the orchestration (the settings, the steps above, the answer); the numerics of
steps 1 and 3–4 are :mod:`.null_space_search`'s, the request check and the ``plan`` entry
:mod:`.planner_base`'s. All configurations of the search are evaluated in batches by
:class:`.serial_chain.SerialChain` (H and J in numpy) and :func:`.indices.indices_batch` (any m).
The search is deterministic (fixed seed), pure and thread-safe (no Pinocchio ``data`` is shared).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .impact_plan import ImpactPlan, linear_outcome, with_sweep
from .indices import PAPER_CONDITIONS, ImpactConditions, IndicesBatch, indices_batch
from .null_space_search import (
    DISTINCT_OPTIMUM,
    TIP_TOLERANCE,
    NullSpaceSearch,
    diverse_best,
    project,
)
from .operational import SingularConfigurationError
from .plan_request import (
    CRITERIA,
    PLANNING_MAX_CONDITION,
    PlanningError,
    check_sampled_settings,
    criterion_score,
)
from .planner_base import ContactPlanner, PlanRequest
from .serial_chain import SerialChain
from .task_indices import ImpactIndices, impact_indices

if TYPE_CHECKING:
    from .arm import ArmModel

#: Random starts per call (plus the nominal configuration), brought onto the self-motion.
DEFAULT_STARTS = 1024
#: Best distinct starts refined by the ascent.
DEFAULT_REFINE = 16
#: Best distinct ascent results polished by sequential quadratic programming.
DEFAULT_POLISH = 4
#: Ascent iterations per call (an upper bound: converged starts stop earlier).
DEFAULT_ITERATIONS = 10
#: Seeds of the ascent are at least this far apart (Euclidean, joint space [rad]).
SEED_SPACING = 0.5
#: Distance kept from every joint limit [rad]: an impact moves the joints, and a configuration
#: on a limit would leave it (the nodes refuse states outside the URDF limits).
DEFAULT_LIMIT_MARGIN = 0.1


@dataclass(frozen=True)
class LocalOptimum:
    """One distinct local optimum found: its configuration [rad] and criterion value."""

    q: np.ndarray
    value: float


@dataclass(frozen=True)
class NullSpacePlan(ImpactPlan):
    """The n-joint planner's answer: a :class:`.impact_plan.ImpactPlan` (with the linear
    model's impact and the stability limit at q) with what the many-start search found.

    Attributes:
        q: joint angles [rad]; dq: net-only approach rates J_H⁺ (v₀ u) [rad/s].
        branch: 0 (no elbow branch for a general arm).
        link_angle: planar arm: absolute angle of the last link Σθᵢ [rad]; spatial: 0.
        wall_angle: planar: angle from u to the last link in (−π, π]; spatial: the angle
            between the tip frame's z axis and u, in [0, π] [rad].
        criterion, criterion_value: the criterion optimised and its value at q.
        a_x, c_x, effective_mass, effective_mass_locked, k_x_over_m_x: the indices at q.
        prediction, peak_force: the 1-D model's answer (eq. 35) and K_e × its peak [N].
        sweep: the local optima (one sample each) when requested, else None.
        local_optima: how many distinct local optima the search ended on.
        optima: those optima, best first.
        starts: starts that reached the contact point.
        tip_error: |tip(q) − p| [m] (Pinocchio's forward kinematics).
    """

    optima: tuple[LocalOptimum, ...] = ()
    starts: int = 0
    tip_error: float = 0.0


@dataclass(frozen=True, kw_only=True)
class NullSpacePlanner(ContactPlanner):
    """Many-start search of the self-motion of a contact point for any serial arm.

    Immutable and thread-safe for :meth:`plan`; build it with :meth:`from_arm`.

    Attributes:
        chain: batched H and J of the arm.
        model: the arm's Pinocchio model (read only; each answer makes its own ``data``).
        tip_frame_id: the tip frame in ``model``.
        kd: diagonal of K_D [N m s/rad].
        lower_limits, upper_limits: joint limits of the search [rad]: the URDF's, moved
            ``limit_margin`` inwards.
        nominal: an extra start (the arm's nominal configuration), or None.
        starts, refine, polish, iterations, seed: search settings (see the module).
        max_condition: configurations with cond(J H⁻¹ Jᵀ) above it count as singular.
    """

    chain: SerialChain
    model: pin.Model
    tip_frame_id: int
    nominal: tuple[float, ...] | None = None
    starts: int = DEFAULT_STARTS
    refine: int = DEFAULT_REFINE
    polish: int = DEFAULT_POLISH
    iterations: int = DEFAULT_ITERATIONS
    seed: int = 0

    @classmethod
    def from_arm(
        cls,
        arm: ArmModel,
        kd: np.ndarray,
        *,
        nominal: np.ndarray | None = None,
        starts: int = DEFAULT_STARTS,
        refine: int = DEFAULT_REFINE,
        polish: int = DEFAULT_POLISH,
        iterations: int = DEFAULT_ITERATIONS,
        seed: int = 0,
        max_condition: float = PLANNING_MAX_CONDITION,
        limit_margin: float = DEFAULT_LIMIT_MARGIN,
    ) -> NullSpacePlanner:
        """Planner for ``arm`` with damping diagonal ``kd`` [N m s/rad].

        The search keeps ``limit_margin`` [rad] from every joint limit (at most a quarter of
        the joint's range).

        Raises:
            ValueError: not a chain of revolute joints, fewer joints than task axes, or bad
                kd / starts / iterations / max_condition.
        """
        chain = SerialChain.from_arm(arm)
        if arm.n <= arm.m:
            raise ValueError(f"the arm has {arm.n} joints for {arm.m} task axes: not redundant")
        kd_checked = cls._checked_kd(kd, arm.n)
        if min(starts, refine, polish, iterations) < 1:
            raise ValueError("starts, refine, polish and iterations must be >= 1")
        cls._check_max_condition(max_condition)
        if not (math.isfinite(limit_margin) and limit_margin >= 0.0):
            raise ValueError(f"limit_margin must be >= 0, got {limit_margin}")
        lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -math.pi)
        upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, math.pi)
        margin = np.minimum(limit_margin, 0.25 * (upper - lower))
        lower, upper = lower + margin, upper - margin
        nom = None
        if nominal is not None:
            nom = tuple(float(v) for v in np.clip(np.asarray(nominal, dtype=float), lower, upper))
        return cls(
            chain=chain,
            model=arm.model,
            tip_frame_id=arm.tip_frame_id,
            kd=kd_checked,
            lower_limits=tuple(float(v) for v in lower),
            upper_limits=tuple(float(v) for v in upper),
            nominal=nom,
            starts=int(starts),
            refine=int(refine),
            polish=int(polish),
            iterations=int(iterations),
            seed=int(seed),
            max_condition=float(max_condition),
        )

    @property
    def dims(self) -> int:
        """Task dimension m (2: planar, 3: spatial)."""
        return len(self.chain.task_axes)

    # --- evaluation ----------------------------------------------------------------------
    def evaluate(
        self,
        q: np.ndarray,
        u: np.ndarray,
        conditions: ImpactConditions = PAPER_CONDITIONS,
    ) -> tuple[IndicesBatch, np.ndarray]:
        """Indices of configurations q (N×n) [rad] along u and their validity.

        Valid: inside the joint limits, cond(J H⁻¹ Jᵀ) ≤ ``max_condition``, finite indices.
        (Whether the tip is on the contact point is the caller's business.)
        """
        H, _, J = self.chain.dynamics(q)
        ind = indices_batch(H, J, u, np.asarray(self.kd), conditions, closed_form=False)
        valid = self.admissible(q, ind.condition)
        return ind, valid & ind.finite()

    def score(
        self, q: np.ndarray, u: np.ndarray, criterion: str, conditions: ImpactConditions
    ) -> np.ndarray:
        """The criterion of each configuration, larger is better; −inf where invalid."""
        return criterion_score(*self.evaluate(q, u, conditions), criterion)

    def project(
        self, q: np.ndarray, point: np.ndarray, iterations: int = 40
    ) -> tuple[np.ndarray, np.ndarray]:
        """Damped least-squares inverse kinematics of every row of q (N×n) onto ``point``
        inside the search's limits (:func:`.null_space_search.project`).

        Returns:
            the configurations (N×n) [rad] and their tip errors |tip − p| (N) [m].
        """
        limits = np.asarray(self.lower_limits), np.asarray(self.upper_limits)
        return project(self.chain, q, point, *limits, iterations)

    # --- search --------------------------------------------------------------------------
    def _search(
        self,
        request: PlanRequest,
        return_sweep: bool,
        *,
        starts: int | None = None,
        h2: float = 1.0,
        control_period: float = 1e-3,
    ) -> NullSpacePlan:
        """The many-start search (see the module) for a request of :meth:`plan`; with
        ``return_sweep`` the sweep holds the starts brought onto the self-motion and the local
        optima, by a_x.

        Args:
            starts: random starts of this call (default: the planner's).
            h2, control_period: the null damping scale (eq. 19) and the controller's period
                [s] of the answer's linear model and stability limit.

        Raises:
            PlanningError: no start reaches the point inside the limits, or all are singular,
                or a bad h2 / control_period.
        """
        check_sampled_settings(h2, control_period)
        point, u, criterion = request.point, request.u, request.criterion
        conditions = request.conditions
        q0 = self._starts(self.starts if starts is None else int(starts))
        q, err = self.project(q0, point)
        on_point = err <= TIP_TOLERANCE
        if not np.any(on_point):
            raise PlanningError(
                f"contact_point unreachable: no configuration inside the joint limits puts the "
                f"tip on {point.tolist()} m (closest {float(np.min(err)):.4g} m off)"
            )
        q = q[on_point]
        f = self.score(q, u, criterion, conditions)
        if not np.any(np.isfinite(f)):
            raise PlanningError(
                "no valid configuration reaches contact_point: every one found is singular"
            )
        q, f = q[np.isfinite(f)], f[np.isfinite(f)]
        samples = q.copy()
        seeds = diverse_best(q, f, self.refine, SEED_SPACING)
        search = NullSpaceSearch(
            self.chain,
            point,
            np.asarray(self.lower_limits),
            np.asarray(self.upper_limits),
            score=lambda x: self.score(x, u, criterion, conditions),
        )
        q, f = search.free_joint_grid(q[seeds], f[seeds])
        q, f = search.ascend(q, f, self.iterations)
        for i in diverse_best(q, f, self.polish):
            q[i], f[i] = search.polish(q[i], f[i])
        q, f = search.free_joint_grid(q, f)
        order = np.argsort(-f)
        optima: list[LocalOptimum] = []
        for i in order:
            if all(np.linalg.norm(q[i] - o.q) > DISTINCT_OPTIMUM for o in optima):
                optima.append(LocalOptimum(q[i].copy(), float(CRITERIA[criterion] * f[i])))
        plan = self._answer(
            optima[0].q, point, u, criterion, conditions, optima, int(on_point.sum())
        )
        linear, stability = linear_outcome(
            *self._matrices(plan.q),
            u,
            np.asarray(self.kd),
            conditions,
            h2=h2,
            control_period=control_period,
        )
        plan = replace(plan, linear=linear, stability=stability)
        if return_sweep:
            plan = self._with_sweep(plan, samples, optima, u, conditions)
        return plan

    def _starts(self, count: int) -> np.ndarray:
        lower, upper = np.asarray(self.lower_limits), np.asarray(self.upper_limits)
        from scipy.stats import qmc

        unit = qmc.Sobol(lower.size, scramble=True, seed=self.seed).random(count)
        q = lower + unit * (upper - lower)
        if self.nominal is not None:
            q = np.vstack((np.asarray(self.nominal), q))
        return q

    # --- the answer ----------------------------------------------------------------------
    def _matrices(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """H [kg m²] and the task rows of J [m/rad] at q from Pinocchio."""
        model = self.model
        data = model.createData()
        H = pin.crba(model, data, q)
        H = np.triu(H) + np.triu(H, 1).T
        J6 = pin.computeFrameJacobian(model, data, q, self.tip_frame_id, pin.LOCAL_WORLD_ALIGNED)
        return H, J6[list(self.chain.task_axes)].copy()

    def _indices(
        self, q: np.ndarray, u: np.ndarray, conditions: ImpactConditions
    ) -> tuple[ImpactIndices, np.ndarray, np.ndarray]:
        """Indices at q from Pinocchio's H⁻¹ and J; also the tip position and rotation."""
        model = self.model
        data = model.createData()
        H_inv = pin.computeMinverse(model, data, q)
        H_inv = np.triu(H_inv) + np.triu(H_inv, 1).T
        J6 = pin.computeFrameJacobian(model, data, q, self.tip_frame_id, pin.LOCAL_WORLD_ALIGNED)
        placement = data.oMf[self.tip_frame_id]
        rows = list(self.chain.task_axes)
        try:
            kd = np.asarray(self.kd)
            ind = impact_indices(
                J6[rows], H_inv, u, kd, conditions, max_condition=self.max_condition
            )
        except SingularConfigurationError as exc:  # pragma: no cover - excluded by the search
            raise PlanningError(str(exc)) from exc
        return ind, np.array(placement.translation)[rows], np.array(placement.rotation)

    def _angles(self, q: np.ndarray, u: np.ndarray, rotation: np.ndarray) -> tuple[float, float]:
        if self.dims == 2:
            link = math.remainder(float(np.sum(q)), 2.0 * math.pi)
            return link, math.remainder(link - math.atan2(u[1], u[0]), 2.0 * math.pi)
        axis = rotation[:, 2]
        return 0.0, math.acos(max(-1.0, min(1.0, float(axis @ u))))

    def _answer(
        self,
        q: np.ndarray,
        point: np.ndarray,
        u: np.ndarray,
        criterion: str,
        conditions: ImpactConditions,
        optima: list[LocalOptimum],
        starts: int,
    ) -> NullSpacePlan:
        ind, tip, rotation = self._indices(q, u, conditions)
        link_angle, wall_angle = self._angles(q, u, rotation)
        return NullSpacePlan(
            q=q.copy(),
            dq=ind.J_H_pinv @ (conditions.approach_speed * u),
            branch=0,
            link_angle=link_angle,
            wall_angle=wall_angle,
            criterion=criterion,
            criterion_value=ind.value(criterion),
            **ind.as_dict(),
            prediction=ind.prediction,
            peak_force=ind.peak_force,
            sweep=None,
            local_optima=len(optima),
            optima=tuple(optima),
            starts=starts,
            tip_error=float(np.linalg.norm(tip - point)),
        )

    def _with_sweep(
        self,
        plan: NullSpacePlan,
        samples: np.ndarray,
        optima: list[LocalOptimum],
        u: np.ndarray,
        conditions: ImpactConditions,
    ) -> NullSpacePlan:
        """``plan`` with the sweep: the valid samples of the self-motion (the starts brought
        onto it, N×n [rad]) and the local optima, by a_x (branch 0)."""
        q = np.vstack((samples, [o.q for o in optima]))
        ind, valid = self.evaluate(q, u, conditions)
        keep = np.flatnonzero(valid)
        keep = keep[np.argsort(ind.a_x[keep], kind="stable")]
        q = q[keep]
        rotations, _ = self.chain.tip_pose(q)
        angles = np.array([self._angles(qi, u, Ri) for qi, Ri in zip(q, rotations, strict=True)])
        branch = np.zeros(q.shape[0], dtype=np.int8)
        return with_sweep(plan, angles[:, 0], branch, angles[:, 1], ind, q, valid=keep)
