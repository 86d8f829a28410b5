"""The impact planner for any serial arm: the best configuration on the self-motion of a point.

For a contact point p the self-motion set S(p) = {θ : tip(θ) = p, θ within the joint limits}
has n − m dimensions (4 for the Panda, 2 for the planar 4R). On it the planner maximises one
criterion of :data:`.plan_request.CRITERIA` (paper Section 4.3, eqs. 33–37; smaller-is-better
ones negated). The landscape has many local optima, some in narrow basins (joints on their
limits, ridges near singular configurations), so the search spends little on each of many
starts and much on few:

1. ``starts`` scrambled-Sobol configurations (and the nominal one) are brought onto S(p) by
   damped least-squares inverse kinematics (:func:`.null_space_search.project`);
2. screening: each takes :data:`SCREEN_ITERATIONS` quasi-Newton steps, the ``refine`` best
   ``iterations`` more (:class:`.ascent.QuasiNewton`, analytic gradients of
   :mod:`.task_gradient`);
3. the ``polish`` best, with their spherical-shoulder twins (:meth:`.NullSpaceSearch.flipped`)
   and a grid over any joint that does not move the tip (the Panda's joint 7), take
   4 × ``iterations`` Newton steps on the tangent space (:class:`.ascent.Newton`);
4. the end points, merged when closer than :data:`DISTINCT_OPTIMUM` rad, are the local optima;
   the best is the answer, its indices recomputed by :func:`.task_indices.impact_indices` on
   Pinocchio's H and J.

Numerics: :mod:`.null_space_search`, :mod:`.ascent`, :mod:`.criterion_batch` (batched H, J:
:class:`.serial_chain.SerialChain`; indices: :class:`.task_batch.TaskBatch`); the request and
``plan``: :mod:`.planner_base`. Deterministic (fixed seed), pure and thread-safe (no Pinocchio
``data`` or cache is shared).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..law.operational import SingularConfigurationError
from ..measures.indices import PAPER_CONDITIONS, ImpactConditions, IndicesBatch, indices_batch
from ..measures.task_indices import ImpactIndices, impact_indices
from ..model.serial_chain import SerialChain
from .contact_configuration import LIMIT_MARGIN, search_limits
from .criterion_batch import signed_criterion, signed_criterion_and_gradient
from .impact_plan import LocalOptimum, NullSpacePlan, linear_outcome, with_sweep
from .linear_refinement import refine_on_linear_model
from .null_space_search import (
    DISTINCT_OPTIMUM,
    IK_ITERATIONS,
    TIP_TOLERANCE,
    NullSpaceSearch,
    diverse_best,
    project,
)
from .plan_request import CRITERIA, PLANNING_MAX_CONDITION, PlanningError, check_sampled_settings
from .planner_base import ContactPlanner, PlanRequest

if TYPE_CHECKING:
    from ..model.arm import ArmModel

#: Random starts per call (plus the nominal configuration), brought onto the self-motion.
DEFAULT_STARTS = 512
#: Best distinct starts kept after the screening.
DEFAULT_REFINE = 96
#: Best distinct screened rows (and their flipped twins) refined by Newton steps.
DEFAULT_POLISH = 16
#: Quasi-Newton steps of the ``refine`` best; Newton steps are four times as many.
DEFAULT_ITERATIONS = 2
#: Quasi-Newton steps of every start on the point.
SCREEN_ITERATIONS = 2
#: Distance kept from every joint limit [rad] (:data:`.contact_configuration.LIMIT_MARGIN`).
DEFAULT_LIMIT_MARGIN = LIMIT_MARGIN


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
        lower, upper = search_limits(arm, limit_margin)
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
        """The criterion of each configuration q (N×n) [rad], signed so that larger is better;
        −inf where invalid (outside the limits, cond(J H⁻¹ Jᵀ) > ``max_condition``, or not
        finite): :meth:`evaluate`'s values, computed for the criterion alone
        (:func:`.criterion_batch.signed_criterion`)."""
        limits = np.asarray(self.lower_limits), np.asarray(self.upper_limits)
        kd = np.asarray(self.kd)
        return signed_criterion(
            self.chain, q, u, kd, criterion, conditions, self.max_condition, limits
        )

    def value_and_gradient(
        self, q: np.ndarray, u: np.ndarray, criterion: str, conditions: ImpactConditions
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`score` of q (K×n) [rad] without the limit test, its analytic gradient (K×n)
        [criterion unit/rad], J (K×m×n) [m/rad] and the tip (K×m) [m]
        (:func:`.criterion_batch.signed_criterion_and_gradient`)."""
        kd = np.asarray(self.kd)
        return signed_criterion_and_gradient(
            self.chain, q, u, kd, criterion, conditions, self.max_condition
        )

    def project(
        self, q: np.ndarray, point: np.ndarray, iterations: int = IK_ITERATIONS
    ) -> tuple[np.ndarray, np.ndarray]:
        """Damped least-squares inverse kinematics of every row of q (N×n) onto ``point``
        inside the search's limits (:func:`.null_space_search.project`).

        Returns:
            the configurations (N×n) [rad] and their tip errors |tip − p| (N) [m].
        """
        limits = np.asarray(self.lower_limits), np.asarray(self.upper_limits)
        return project(self.chain, q, point, *limits, iterations)

    def stages(self, seeds: int) -> list[tuple[int, int, str]]:
        """The screening's stages (rows kept, steps, method) from ``seeds`` starts on the point
        (step 2 of the module)."""
        return [
            (seeds, SCREEN_ITERATIONS, "quasi-newton"),
            (self.refine, self.iterations, "quasi-newton"),
        ]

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
        samples = q[on_point]  # the sweep's samples of the self-motion (the valid ones kept)
        search = NullSpaceSearch(
            self.chain,
            point,
            np.asarray(self.lower_limits),
            np.asarray(self.upper_limits),
            score=lambda x: self.score(x, u, criterion, conditions),
            gradient=lambda x: self.value_and_gradient(x, u, criterion, conditions),
        )
        q, f = search.ascend(q[on_point], self.stages(int(on_point.sum())))
        if q.shape[0] == 0:
            raise PlanningError(
                "no valid configuration reaches contact_point: every one found is singular"
            )
        q = q[: self.polish]
        q = np.concatenate((q, search.flipped(q)))
        q, f = search.free_joint_grid(q, search.score(q))
        best = diverse_best(q, f, self.polish)
        q, f = search.ascend(q[best], [(best.size, 4 * self.iterations, "newton")])
        distinct = diverse_best(q, f, f.size, DISTINCT_OPTIMUM)
        optima = [LocalOptimum(q[i].copy(), float(CRITERIA[criterion] * f[i])) for i in distinct]
        if criterion == "peak_penetration":  # ranked by eq. 35: the linear model's least near it
            limits, kd = (np.asarray(self.lower_limits), np.asarray(self.upper_limits)), self.kd
            sampled = {"h2": h2, "control_period": control_period}
            q_best, peak = refine_on_linear_model(
                self.chain, optima[0].q, point, limits, u, np.asarray(kd), conditions, **sampled
            )
            optima[0] = LocalOptimum(q_best, peak)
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
        value = linear.peak_penetration if linear and criterion == "peak_penetration" else None
        plan = replace(plan, linear=linear, stability=stability)
        plan = replace(plan, criterion_value=value) if value is not None else plan
        if return_sweep:
            plan = self._with_sweep(plan, samples, optima, u, conditions)
        return plan

    def _starts(self, count: int) -> np.ndarray:
        """``count`` scrambled-Sobol configurations inside the limits [rad] (the first of the
        next power of two, as scipy wants), after the nominal configuration when given."""
        lower, upper = np.asarray(self.lower_limits), np.asarray(self.upper_limits)
        from scipy.stats import qmc

        sobol = qmc.Sobol(lower.size, scramble=True, seed=self.seed)
        unit = sobol.random_base2(max(0, math.ceil(math.log2(max(count, 1)))))[:count]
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
