"""What the planners of any serial arm share: the chain, its starts, criteria and the answer.

Both planners of a self-motion without a closed form — searched (r ≥ 2, :mod:`.null_space`)
and traced (r = 1, :mod:`.traced_self_motion`) — work on the batched kinematics of
:class:`.serial_chain.SerialChain` inside the search's joint limits (the URDF's less a margin,
:func:`.contact_configuration.search_limits`), start from scrambled-Sobol configurations
brought onto the contact point by damped least-squares inverse kinematics
(:func:`.null_space_search.project`), judge configurations by a criterion of
:data:`.plan_request.CRITERIA` (eqs. 33–37, :func:`.criterion_batch.signed_criterion`) and answer
with a :class:`.impact_plan.NullSpacePlan` whose indices are recomputed on Pinocchio's H and J
(:func:`.task_indices.impact_indices`), with the sampled linear model's impact and the stability
limit of the sampled loop there. :class:`ChainPlanner` holds that; its subclasses add their
search (``_search``). Pure and thread-safe: no Pinocchio ``data`` or cache is shared.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..law.operational import SingularConfigurationError
from ..measures.indices import PAPER_CONDITIONS, ImpactConditions, IndicesBatch, indices_batch
from ..measures.task_indices import ImpactIndices, impact_indices
from ..model.serial_chain import SerialChain
from .contact_configuration import LIMIT_MARGIN, search_limits
from .criterion_batch import signed_criterion
from .impact_plan import LocalOptimum, NullSpacePlan, linear_outcome, with_sweep
from .null_space_search import IK_ITERATIONS, TIP_TOLERANCE, project
from .plan_request import PlanningError
from .planner_base import ContactPlanner, PlanRequest

if TYPE_CHECKING:
    from ..model.arm import ArmModel

#: Distance kept from every joint limit [rad] (:data:`.contact_configuration.LIMIT_MARGIN`).
DEFAULT_LIMIT_MARGIN = LIMIT_MARGIN


@dataclass(frozen=True, kw_only=True)
class ChainPlanner(ContactPlanner):
    """Base of the planners of any serial arm (see the module); immutable and thread-safe.

    Attributes:
        chain: batched H and J of the arm.
        model: the arm's Pinocchio model (read only; each answer makes its own ``data``).
        tip_frame_id: the tip frame in ``model``.
        kd: diagonal of K_D [N m s/rad].
        lower_limits, upper_limits: joint limits of the search [rad]: the URDF's, moved
            ``limit_margin`` inwards.
        nominal: an extra start (the arm's nominal configuration), or None.
        starts: scrambled-Sobol starts per call; seed: their scrambling.
        max_condition: configurations with cond(J H⁻¹ Jᵀ) above it count as singular.
    """

    chain: SerialChain
    model: pin.Model
    tip_frame_id: int
    nominal: tuple[float, ...] | None = None
    starts: int
    seed: int = 0

    @classmethod
    def _chain_fields(
        cls,
        arm: ArmModel,
        kd: np.ndarray,
        *,
        nominal: np.ndarray | None,
        starts: int,
        seed: int,
        max_condition: float,
        limit_margin: float,
    ) -> dict[str, Any]:
        """The fields of a chain planner for ``arm`` with damping diagonal ``kd``
        [N m s/rad], its search keeping ``limit_margin`` [rad] from every joint limit (at
        most a quarter of the joint's range).

        Raises:
            ValueError: not a chain of revolute joints, fewer joints than task axes, or bad
                kd / starts / max_condition.
        """
        chain = SerialChain.from_arm(arm)
        if arm.n <= arm.m:
            raise ValueError(f"the arm has {arm.n} joints for {arm.m} task axes: not redundant")
        kd_checked = cls._checked_kd(kd, arm.n)
        if starts < 1:
            raise ValueError("starts must be >= 1")
        cls._check_max_condition(max_condition)
        lower, upper = search_limits(arm, limit_margin)
        nom = None
        if nominal is not None:
            nom = tuple(float(v) for v in np.clip(np.asarray(nominal, dtype=float), lower, upper))
        return {
            "chain": chain,
            "model": arm.model,
            "tip_frame_id": arm.tip_frame_id,
            "kd": kd_checked,
            "lower_limits": tuple(float(v) for v in lower),
            "upper_limits": tuple(float(v) for v in upper),
            "nominal": nom,
            "starts": int(starts),
            "seed": int(seed),
            "max_condition": float(max_condition),
        }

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

    # --- starts and the answer -----------------------------------------------------------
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

    def _on_point(self, point: np.ndarray, count: int) -> np.ndarray:
        """``count`` starts (:meth:`_starts`) brought onto the contact point by :meth:`project`:
        those that reach it (K×n) [rad], the samples of its self-motion.

        Raises:
            PlanningError: none reaches the point inside the limits.
        """
        q, err = self.project(self._starts(count), point)
        on_point = err <= TIP_TOLERANCE
        if not np.any(on_point):
            raise PlanningError(
                f"contact_point unreachable: no configuration inside the joint limits puts the "
                f"tip on {point.tolist()} m (closest {float(np.min(err)):.4g} m off)"
            )
        return q[on_point]

    def _finished_plan(
        self,
        request: PlanRequest,
        optima: list[LocalOptimum],
        samples: np.ndarray,
        starts: int,
        return_sweep: bool,
        *,
        h2: float,
        control_period: float,
    ) -> NullSpacePlan:
        """The answer at the best of ``optima`` (best first; for ``peak_penetration`` the first
        one's value is the linear model's peak [m]): its indices recomputed on Pinocchio's H and
        J, the linear model's impact and the sampled loop's stability limit there (h2, the
        control period [s]), and with ``return_sweep`` the sweep of ``samples`` (K×n [rad], on
        the self-motion) and the optima; ``starts``: the starts that reached the point."""
        point, u, criterion = request.point, request.u, request.criterion
        conditions = request.conditions
        plan = self._answer(
            optima[0].q, point, u, criterion, conditions, optima, starts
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
