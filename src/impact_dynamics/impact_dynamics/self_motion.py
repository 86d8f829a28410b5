"""The impact planner's search over the self-motion of a contact point (paper Section 4.3).

For a fixed contact point p the planar 3R arm has a one-dimensional self-motion per elbow branch,
parameterised by the last link's absolute angle φ [rad] (:mod:`.planar_ik`). Along it the
configuration indices of eqs. 33–37 change; the planner returns the configuration that is best
for one criterion:

- ``a_x`` (max): effective damping uᵀ A u, A = h1 J H⁻¹ K_D J_H⁺ (eqs. 33–35) [1/s];
- ``k_x_over_m_x`` (max): (uᵀ K_T u)/(uᵀ M u) with K_T = (J K_D⁻¹ Jᵀ)⁻¹ (eqs. 36–37) [1/s];
- ``effective_mass`` (min): the mass a frictionless wall feels, 1/(uᵀ M⁻¹ u) [kg];
- ``peak_penetration`` (min): the peak penetration [m] of the sampled linear impact model
  (:mod:`.sampled_impact`: joint space at the configuration, the controller's torque held over
  each control period, null motion and sliding kept), for h1, h2 and the control period of the
  request; the paper's eq. 35 (ẍ + a_x ẋ + c_x x = 0) is still reported beside it.

u = −n is the impact direction for the wall's outward normal n.

The search is global: a dense grid over every reachable φ interval of both branches (singular
and joint-limit-violating samples excluded), then a refinement of the best local
maxima of the grid to ``tolerance`` (default 1e-6 rad) by a section search run for all
candidates at once (:meth:`SelfMotionPlanner._refine`).

Speed comes from batch evaluation: the inverse kinematics (:meth:`.Planar3R.inverse_batch`),
H and J (:class:`.planar_chain.PlanarChainDynamics`) and the indices
(:func:`.indices.indices_batch`) of many samples in one numpy pass each. The values reported for
the chosen configuration are recomputed at that one configuration
(:func:`.indices.configuration_indices`, :func:`.impact_1d.predict_impact`).

Everything here is pure and thread-safe: no Pinocchio ``data`` is shared, only immutable arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from .impact_1d import ImpactPrediction, predict_impact
from .indices import IndicesBatch, configuration_indices, indices_batch
from .operational import SingularConfigurationError
from .planar_chain import PlanarChainDynamics
from .planar_ik import Planar3R, UnreachableError, wrap_angle
from .sampled_impact import SampledImpactModel
from .sampled_simulation import LinearImpact, peak_penetration_sampled_batch
from .sampled_stability import StabilityLimit, stable_h1_limit

if TYPE_CHECKING:
    from .arm import ArmModel

#: criterion name → +1 when larger is better, −1 when smaller is better.
CRITERIA: dict[str, int] = {
    "a_x": 1,
    "k_x_over_m_x": 1,
    "effective_mass": -1,
    "peak_penetration": -1,
}
DEFAULT_CRITERION = "a_x"

#: Default condition number of J H⁻¹ Jᵀ above which a sample counts as singular.
PLANNING_MAX_CONDITION = 1e4
#: Default number of grid samples per branch over a full turn of φ.
DEFAULT_SAMPLES = 720
#: Default refinement tolerance on φ [rad].
DEFAULT_TOLERANCE = 1e-6
#: Grid local maxima refined per call.
DEFAULT_CANDIDATES = 4
#: Largest out-of-plane component accepted (relative for the normal, [m] for the point).
PLANE_TOLERANCE = 1e-6

#: Samples per bracket and stage of the refinement (odd, so the centre is a sample).
REFINE_POINTS = 33
#: Accepted ranges of a request's numbers (inclusive). Far beyond any real impact, and narrow
#: enough that nothing in the search overflows: a request outside them is refused by name.
REQUEST_RANGES: dict[str, tuple[float, float]] = {
    "approach_speed": (0.0, 100.0),  # [m/s]
    "h1": (1e-6, 1e3),
    "wall_stiffness": (1.0, 1e10),  # [N/m]
    "contact_point": (-1e6, 1e6),  # [m], each coordinate
}


class PlanningError(ValueError):
    """The request cannot be planned; the message says which input is wrong and why."""


# --- the planner ---------------------------------------------------------------------------
@dataclass(frozen=True)
class SelfMotionSweep:
    """The valid grid samples of the self-motion (for the paper's Figures 7 and 8).

    Attributes (arrays of equal length): link_angle φ [rad], branch (±1), wall_angle [rad],
    a_x [1/s], k_x_over_m_x [1/s], effective_mass [kg] (free), peak_penetration [m].
    """

    link_angle: np.ndarray
    branch: np.ndarray
    wall_angle: np.ndarray
    a_x: np.ndarray
    k_x_over_m_x: np.ndarray
    effective_mass: np.ndarray
    peak_penetration: np.ndarray


@dataclass(frozen=True)
class ImpactPlan:
    """The planner's answer for one contact point and wall.

    Attributes:
        q: joint angles [rad]; dq: net-only approach rates J_H⁺ (v₀ u) [rad/s].
        branch: +1 (θ₂ > 0) or −1 (θ₂ < 0).
        link_angle: absolute angle φ of the last link [rad].
        wall_angle: angle from the impact direction u to the last link, in (−π, π] [rad].
        criterion, criterion_value: the criterion optimised and its value at q.
        a_x [1/s], c_x [1/s²], effective_mass [kg] (1/(uᵀM⁻¹u)), effective_mass_locked [kg]
            (uᵀ M u), k_x_over_m_x [1/s]: the indices at q.
        prediction: the 1-D model's peak penetration, time to peak and separation (eq. 35).
        peak_force: K_e × peak penetration [N].
        sweep: the grid samples when requested, else None.
        linear: the sampled linear model's impact at q (h1, h2, control period of the plan).
        stability: the h1 limit of the sampled loop at q (its h2, K_D, wall and period).
    """

    q: np.ndarray
    dq: np.ndarray
    branch: int
    link_angle: float
    wall_angle: float
    criterion: str
    criterion_value: float
    a_x: float
    c_x: float
    effective_mass: float
    effective_mass_locked: float
    k_x_over_m_x: float
    prediction: ImpactPrediction
    peak_force: float
    sweep: SelfMotionSweep | None
    linear: LinearImpact | None = None
    stability: StabilityLimit | None = None
    #: distinct local optima the search ended on (0: the grid search does not count them)
    local_optima: int = 0


@dataclass(frozen=True)
class SelfMotionPlanner:
    """Global search of the self-motion of a contact point for the best impact configuration.

    Immutable and thread-safe; build it once with :meth:`from_arm`.

    Attributes:
        geometry: link lengths for the inverse kinematics.
        dynamics: closed-form H and J.
        kd: diagonal of K_D [N m s/rad] (Table 1).
        lower_limits, upper_limits: joint position limits [rad].
        samples: grid samples per branch over a full turn of φ (fewer on shorter intervals).
        tolerance: refinement tolerance on φ [rad].
        candidates: grid local maxima refined.
        max_condition: samples with cond(J H⁻¹ Jᵀ) above it are treated as singular.
    """

    geometry: Planar3R
    dynamics: PlanarChainDynamics
    kd: tuple[float, ...]
    lower_limits: tuple[float, ...]
    upper_limits: tuple[float, ...]
    samples: int = DEFAULT_SAMPLES
    tolerance: float = DEFAULT_TOLERANCE
    candidates: int = DEFAULT_CANDIDATES
    max_condition: float = PLANNING_MAX_CONDITION

    @classmethod
    def from_arm(
        cls,
        arm: ArmModel,
        kd: np.ndarray,
        *,
        samples: int = DEFAULT_SAMPLES,
        tolerance: float = DEFAULT_TOLERANCE,
        candidates: int = DEFAULT_CANDIDATES,
        max_condition: float = PLANNING_MAX_CONDITION,
    ) -> SelfMotionPlanner:
        """Planner for ``arm`` (a planar 3R) with damping diagonal ``kd`` [N m s/rad].

        Raises:
            ValueError: not a planar 3R chain, or bad kd / samples / tolerance / max_condition.
        """
        dynamics = PlanarChainDynamics.from_arm(arm)
        if dynamics.n != 3:
            raise ValueError(f"the self-motion planner needs a planar 3R arm, got {dynamics.n}")
        kd_arr = np.asarray(kd, dtype=float)
        if kd_arr.shape != (3,) or not np.all(np.isfinite(kd_arr)) or np.any(kd_arr <= 0):
            raise ValueError(f"kd must be 3 finite values > 0, got {kd!r}")
        if samples < 16:
            raise ValueError(f"samples must be >= 16, got {samples}")
        if not (math.isfinite(tolerance) and tolerance > 0):
            raise ValueError(f"tolerance must be > 0, got {tolerance}")
        if candidates < 1:
            raise ValueError(f"candidates must be >= 1, got {candidates}")
        if not (max_condition > 1.0):
            raise ValueError(f"max_condition must be > 1, got {max_condition}")
        geometry = Planar3R(
            (dynamics.link_lengths[0], dynamics.link_lengths[1], dynamics.tip_length)
        )
        return cls(
            geometry=geometry,
            dynamics=dynamics,
            kd=tuple(float(k) for k in kd_arr),
            lower_limits=tuple(float(v) for v in arm.lower_limits),
            upper_limits=tuple(float(v) for v in arm.upper_limits),
            samples=int(samples),
            tolerance=float(tolerance),
            candidates=int(candidates),
            max_condition=float(max_condition),
        )

    # --- evaluation ----------------------------------------------------------------------
    def evaluate(
        self,
        point: np.ndarray,
        u: np.ndarray,
        link_angle: np.ndarray,
        branch: np.ndarray,
        *,
        h1: float,
        wall_stiffness: float,
        approach_speed: float,
        h2: float = 1.0,
        control_period: float = 1e-3,
        linear: bool = False,
    ) -> tuple[np.ndarray, IndicesBatch, np.ndarray]:
        """Configurations, indices and validity of samples (φ [rad], branch ±1) of the self-motion.

        A sample is valid when its wrist is reachable, it is inside the joint limits, it is not
        singular (cond(J H⁻¹ Jᵀ) ≤ ``max_condition``) and every index is finite. With
        ``linear`` the indices' ``peak_penetration`` is the sampled linear model's (h1, h2,
        ``control_period``; :func:`.sampled_impact.peak_penetration_sampled_batch`) instead
        of eq. 35's.
        """
        q, reachable = self.geometry.inverse_batch(point, link_angle, branch)
        H, J, _ = self.dynamics.kinematics_batch(q)
        ind = indices_batch(
            H,
            J,
            u,
            np.asarray(self.kd),
            h1=h1,
            wall_stiffness=wall_stiffness,
            approach_speed=approach_speed,
        )
        lower, upper = np.asarray(self.lower_limits), np.asarray(self.upper_limits)
        valid = reachable & np.all((q >= lower) & (q <= upper), axis=1)
        valid &= ind.condition <= self.max_condition
        if linear:
            penetration = np.full(valid.size, np.nan)
            penetration[valid] = peak_penetration_sampled_batch(
                H[valid],
                J[valid],
                u,
                self.kd,
                h1=h1,
                h2=h2,
                wall_stiffness=wall_stiffness,
                approach_speed=approach_speed,
                period=control_period,
            )
            ind = replace(ind, peak_penetration=penetration)
        for values in (ind.a_x, ind.c_x, ind.k_x_over_m_x, ind.peak_penetration):
            valid &= np.isfinite(values)
        return q, ind, valid

    def _score(self, ind: IndicesBatch, valid: np.ndarray, criterion: str) -> np.ndarray:
        score = CRITERIA[criterion] * ind.criterion(criterion)
        return np.where(valid, score, -np.inf)

    # --- search --------------------------------------------------------------------------
    def plan(
        self,
        contact_point: np.ndarray,
        wall_normal: np.ndarray,
        *,
        criterion: str = DEFAULT_CRITERION,
        approach_speed: float = 0.1,
        h1: float = 1.0,
        wall_stiffness: float = 1e5,
        return_sweep: bool = False,
        h2: float = 1.0,
        control_period: float = 1e-3,
    ) -> ImpactPlan:
        """The configuration on the self-motion of ``contact_point`` best for ``criterion``.

        Args:
            contact_point: the wall point the tip touches, (x, y) or (x, y, z≈0) [m].
            wall_normal: the wall's outward normal n (toward the arm), any length > 0, in the
                arm's x–y plane; the impact direction is u = −n/|n|.
            criterion: a key of :data:`CRITERIA` ("" means ``a_x``).
            approach_speed: v₀ ≥ 0 along u [m/s].
            h1: net damping scale > 0 (eq. 18).
            wall_stiffness: K_e > 0 [N/m].
            return_sweep: include the grid samples in the answer.
            h2: null damping scale ≥ 0 (eq. 19), for the linear model and the stability limit.
            control_period: the controller's period T ≥ 0 [s] (0: the continuous law), ditto.

        Raises:
            PlanningError: bad input, unreachable point, or no valid configuration.
        """
        point, u = check_request(
            contact_point, wall_normal, criterion, approach_speed, h1, wall_stiffness
        )
        for name, value in (("h2", h2), ("control_period", control_period)):
            if not (math.isfinite(value) and value >= 0.0):
                raise PlanningError(f"{name} must be finite and >= 0, got {value!r}")
        criterion = criterion or DEFAULT_CRITERION
        try:
            intervals = self.geometry.link_angle_range(point)
        except UnreachableError as exc:
            raise PlanningError(f"contact_point unreachable: {exc}") from exc
        kw = {
            "h1": h1,
            "wall_stiffness": wall_stiffness,
            "approach_speed": approach_speed,
            "h2": h2,
            "control_period": control_period,
            "linear": criterion == "peak_penetration",
        }

        # 1. the grid: both branches over every reachable interval
        segments: list[tuple[np.ndarray, int]] = []
        for lo, hi in intervals:
            count = max(16, math.ceil(self.samples * (hi - lo) / (2.0 * math.pi)) + 1)
            phi = np.linspace(lo, hi, count)
            segments.extend((phi, b) for b in (1, -1))
        phis = np.concatenate([phi for phi, _ in segments])
        branches = np.concatenate([np.full(phi.size, b, dtype=np.int8) for phi, b in segments])
        _, ind, valid = self.evaluate(point, u, phis, branches, **kw)
        score = self._score(ind, valid, criterion)
        if not np.any(valid):
            raise PlanningError(
                "no valid configuration reaches contact_point: every sample of its self-motion "
                "is singular or outside the joint limits"
            )

        # 2. candidates: local maxima of the grid per segment, best first
        lows, highs, starts, cand_branch = [], [], [], []
        offset = 0
        for phi, b in segments:
            s = score[offset : offset + phi.size]
            left = np.concatenate(([-np.inf], s[:-1]))
            right = np.concatenate((s[1:], [-np.inf]))
            for i in np.flatnonzero(np.isfinite(s) & (s >= left) & (s >= right)):
                lows.append(phi[max(i - 1, 0)])
                highs.append(phi[min(i + 1, phi.size - 1)])
                starts.append(s[i])
                cand_branch.append(b)
            offset += phi.size
        order = np.argsort(starts)[::-1][: self.candidates]
        lo = np.asarray(lows)[order]
        hi = np.asarray(highs)[order]
        cb = np.asarray(cand_branch, dtype=np.int8)[order]

        # 3. refine all candidates at once on [lo, hi]
        phi_best = self._refine(point, u, lo, hi, cb, criterion, kw)
        best_grid = int(np.argmax(score))
        phi_all = np.concatenate((phi_best, [phis[best_grid]]))
        b_all = np.concatenate((cb, [branches[best_grid]]))
        _, ind_all, valid_all = self.evaluate(point, u, phi_all, b_all, **kw)
        final = self._score(ind_all, valid_all, criterion)
        k = int(np.argmax(final))
        plan = self._answer(
            point,
            u,
            float(phi_all[k]),
            int(b_all[k]),
            criterion,
            h1,
            wall_stiffness,
            approach_speed,
            h2=h2,
            control_period=control_period,
        )
        if return_sweep:
            plan = _with_sweep(plan, phis[valid], branches[valid], u, ind, valid)
        return plan

    def _refine(
        self,
        point: np.ndarray,
        u: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        branch: np.ndarray,
        criterion: str,
        kw: dict[str, float | bool],
    ) -> np.ndarray:
        """Maximise the score on each bracket [lo, hi] to ``tolerance``, all brackets at once.

        A section search with :data:`REFINE_POINTS` points per stage instead of golden
        section's one: each stage samples every bracket uniformly in one batch evaluation and
        keeps ± one spacing around its best sample, shrinking the bracket by
        (REFINE_POINTS − 1)/2 per stage (golden section: 1.618 per evaluation, so ~20
        sequential evaluations instead of 4 for 1e-6 rad). Like golden section it converges to
        the maximum of a bracket on which the score is unimodal.

        Returns:
            the refined φ of each bracket [rad], within ``tolerance`` of its maximum.
        """
        offsets = np.linspace(-1.0, 1.0, REFINE_POINTS)
        centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        rows = np.arange(lo.size)
        branches = np.repeat(branch, REFINE_POINTS)
        while True:
            x = np.clip(
                centre[:, None] + half[:, None] * offsets[None, :], lo[:, None], hi[:, None]
            )
            _, ind, valid = self.evaluate(point, u, x.ravel(), branches, **kw)
            score = self._score(ind, valid, criterion).reshape(x.shape)
            centre = x[rows, np.argmax(score, axis=1)]
            half = half * (2.0 / (REFINE_POINTS - 1))
            if float(np.max(half)) <= self.tolerance:
                return centre

    def _answer(
        self,
        point: np.ndarray,
        u: np.ndarray,
        phi: float,
        branch: int,
        criterion: str,
        h1: float,
        wall_stiffness: float,
        approach_speed: float,
        *,
        h2: float = 1.0,
        control_period: float = 1e-3,
    ) -> ImpactPlan:
        """Recompute the indices at one configuration with the single-configuration functions;
        the linear model's impact (exact, :meth:`.SampledImpactModel.simulate`) and the
        stability limit of the sampled loop there."""
        try:
            q = self.geometry.inverse(point, phi, branch)
        except UnreachableError as exc:  # pragma: no cover - the search only keeps reachable φ
            raise PlanningError(str(exc)) from exc
        H, J, _ = self.dynamics.kinematics_batch(q[None, :])
        H, J = H[0], J[0]
        kd = np.asarray(self.kd)
        try:
            ind = configuration_indices(
                H,
                J,
                u,
                kd,
                h1=h1,
                wall_stiffness=wall_stiffness,
                max_condition=self.max_condition,
            )
        except SingularConfigurationError as exc:  # pragma: no cover - excluded by the search
            raise PlanningError(str(exc)) from exc
        prediction = predict_impact(max(ind.a_x, 0.0), ind.c_x, approach_speed)
        model = SampledImpactModel.from_matrices(
            H, J, u, kd, h1=h1, h2=h2, wall_stiffness=wall_stiffness, period=control_period
        )
        linear = model.simulate(approach_speed=approach_speed) if approach_speed > 0 else None
        values = {
            **ind.as_dict(),
            "peak_penetration": linear.peak_penetration if linear else 0.0,
        }
        return ImpactPlan(
            q=q,
            dq=ind.operational.J_H_pinv @ (approach_speed * u),
            branch=branch,
            link_angle=wrap_angle(phi),
            wall_angle=wrap_angle(phi - math.atan2(u[1], u[0])),
            criterion=criterion,
            criterion_value=float(values[criterion]),
            a_x=ind.a_x,
            c_x=ind.c_x,
            effective_mass=ind.effective_mass,
            effective_mass_locked=ind.effective_mass_locked,
            k_x_over_m_x=ind.k_x_over_m_x,
            prediction=prediction,
            peak_force=prediction.peak_force(wall_stiffness),
            sweep=None,
            linear=linear,
            stability=stable_h1_limit(model, tolerance=1e-5),
        )


def _with_sweep(
    plan: ImpactPlan,
    phis: np.ndarray,
    branches: np.ndarray,
    u: np.ndarray,
    ind: IndicesBatch,
    valid: np.ndarray,
) -> ImpactPlan:
    sweep = SelfMotionSweep(
        link_angle=wrap_angle(phis),
        branch=branches,
        wall_angle=wrap_angle(phis - math.atan2(u[1], u[0])),
        a_x=ind.a_x[valid],
        k_x_over_m_x=ind.k_x_over_m_x[valid],
        effective_mass=ind.effective_mass[valid],
        peak_penetration=ind.peak_penetration[valid],
    )
    return ImpactPlan(**{**plan.__dict__, "sweep": sweep})


def check_request(
    contact_point: np.ndarray,
    wall_normal: np.ndarray,
    criterion: str,
    approach_speed: float,
    h1: float,
    wall_stiffness: float,
    dims: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Validate a planning request for a ``dims``-D task (2: a planar arm, 3: a spatial one);
    return the contact point and the unit impact direction u = −n/|n|, both ``dims`` long.

    The numbers must lie in :data:`REQUEST_RANGES`; a planar task takes (x, y) or (x, y, 0) and
    needs z = 0 in the point and the normal.

    Raises:
        PlanningError: the first problem found, naming the field.
    """
    if criterion and criterion not in CRITERIA:
        raise PlanningError(
            f"criterion: unknown {criterion!r}; expected one of {', '.join(CRITERIA)} "
            "(empty means a_x)"
        )
    for name, value in (
        ("approach_speed", approach_speed),
        ("h1", h1),
        ("wall_stiffness", wall_stiffness),
    ):
        if not math.isfinite(value):
            raise PlanningError(f"{name} must be finite, got {value!r}")
        low, high = REQUEST_RANGES[name]
        if not low <= value <= high:
            raise PlanningError(f"{name} must be in [{low:g}, {high:g}], got {value!r}")
    sizes = "2 or 3" if dims == 2 else "3 (a spatial arm: 3-D)"
    n = np.asarray(wall_normal, dtype=float).ravel()
    if n.size not in (dims, 3) or not np.all(np.isfinite(n)):
        raise PlanningError(f"wall_normal must be finite, {sizes} numbers, got {n.tolist()}")
    # |n| of huge components overflows, of tiny ones underflows: scale by the largest first
    scale = float(np.max(np.abs(n)))
    n = n / scale if scale > 0.0 else n
    if float(np.linalg.norm(n)) * scale < 1e-9:
        raise PlanningError(f"wall_normal must be non-zero, got {(n * scale).tolist()}")
    p = np.asarray(contact_point, dtype=float).ravel()
    if p.size not in (dims, 3) or not np.all(np.isfinite(p)):
        raise PlanningError(f"contact_point must be finite, {sizes} numbers, got {p.tolist()}")
    low, high = REQUEST_RANGES["contact_point"]
    if not np.all((p >= low) & (p <= high)):
        raise PlanningError(
            f"contact_point coordinates must be in [{low:g}, {high:g}] m, got {p.tolist()}"
        )
    if dims == 2:
        if n.size == 3 and abs(n[2]) > PLANE_TOLERANCE * float(np.linalg.norm(n)):
            raise PlanningError(
                f"wall_normal must lie in the arm's x-y plane (z = 0), got {(n * scale).tolist()}"
            )
        if p.size == 3 and abs(p[2]) > PLANE_TOLERANCE:
            raise PlanningError(
                f"contact_point must lie in the arm's x-y plane (z = 0), got z = {p[2]:.6g} m"
            )
        n, p = n[:2], p[:2]
    return p.copy(), -n / float(np.linalg.norm(n))
