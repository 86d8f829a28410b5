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

Speed comes from batch evaluation: :class:`PlanarChainDynamics` computes H and J of a planar
serial chain of revolute z joints in closed form for many configurations in one numpy pass (its
parameters are read from the Pinocchio model; tests check it against Pinocchio's ``crba`` and
frame Jacobian). The values reported for the chosen configuration are recomputed with the
single-configuration functions of :mod:`.operational`, :mod:`.indices` and :mod:`.impact_1d`.

Everything here is pure and thread-safe: no Pinocchio ``data`` is shared, only immutable arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from .impact_1d import ImpactPrediction, predict_impact
from .indices import (
    cartesian_damping,
    damping_map,
    damping_to_mass_ratio,
    effective_damping,
    effective_stiffness_ratio,
)
from .operational import (
    SingularConfigurationError,
    effective_mass_free,
    effective_mass_locked,
    operational_inertia,
)
from .planar_ik import Planar3R, UnreachableError, wrap_angle
from .sampled_impact import (
    LinearImpact,
    SampledImpactModel,
    StabilityLimit,
    peak_penetration_sampled_batch,
    stable_h1_limit,
)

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


# --- closed-form dynamics of a planar chain --------------------------------------------------
@dataclass(frozen=True)
class PlanarChainDynamics:
    """H(θ) and J(θ) of a planar serial chain of revolute z joints, batched over configurations.

    Body i (joint i's child) has mass mᵢ [kg], centre of mass at (cxᵢ, cyᵢ) [m] in its joint
    frame, and inertia izzᵢ [kg m²] about its centre of mass. Joint i+1 sits ``link_lengths[i]``
    [m] along body i's x axis; the tip ``tip_length`` [m] along the last body's x axis.

    With absolute angles αᵢ = θ₁ + … + θᵢ, point x on body i has Jacobian columns
    z × (x − pⱼ) for joints j ≤ i, and H = Σᵢ mᵢ J_{c,i}ᵀ J_{c,i} + izzᵢ J_{ω,i}ᵀ J_{ω,i} (eq. 1).
    """

    link_lengths: tuple[float, ...]
    tip_length: float
    masses: tuple[float, ...]
    com: tuple[tuple[float, float], ...]
    izz: tuple[float, ...]

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.masses)

    @classmethod
    def from_arm(cls, arm: ArmModel) -> PlanarChainDynamics:
        """Read the chain's parameters from a Pinocchio arm (bodies merged over fixed joints).

        Raises:
            ValueError: the arm is not a planar chain of revolute z joints with world x/y task
                axes and joint frames offset along their parent's x axis.
        """
        model = arm.model
        if tuple(arm.task_axes) != (0, 1):
            raise ValueError("the planar chain needs task axes (x, y)")
        lengths: list[float] = []
        masses, com, izz = [], [], []
        for i in range(1, model.njoints):
            if model.joints[i].shortname() != "JointModelRZ":
                raise ValueError(f"joint {model.names[i]} is not a revolute joint about z")
            placement = model.jointPlacements[i]
            if not np.allclose(placement.rotation, np.eye(3), atol=1e-12):
                raise ValueError(f"joint {model.names[i]} has a rotated placement")
            t = np.asarray(placement.translation)
            if abs(t[1]) > 1e-12 or abs(t[2]) > 1e-12:
                raise ValueError(f"joint {model.names[i]} is not offset along its parent's x")
            if i > 1:
                lengths.append(float(t[0]))
            elif np.linalg.norm(t) > 1e-12:
                raise ValueError("the first joint must sit at the world origin")
            inertia = model.inertias[i]
            masses.append(float(inertia.mass))
            com.append((float(inertia.lever[0]), float(inertia.lever[1])))
            izz.append(float(inertia.inertia[2, 2]))
        frame = model.frames[arm.tip_frame_id]
        if frame.parentJoint != model.njoints - 1:
            raise ValueError("the tip frame must be attached to the last joint")
        tip = np.asarray(frame.placement.translation)
        if abs(tip[1]) > 1e-12 or abs(tip[2]) > 1e-12:
            raise ValueError("the tip must lie on the last body's x axis")
        return cls(tuple(lengths), float(tip[0]), tuple(masses), tuple(com), tuple(izz))

    def kinematics_batch(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """H [kg m²] (N×n×n), J [m/rad] (N×2×n) and tip position [m] (N×2) for q (N×n) [rad]."""
        q = np.asarray(q, dtype=float)
        n = self.n
        if q.ndim != 2 or q.shape[1] != n:
            raise ValueError(f"q must have shape (N, {n}), got {q.shape}")
        alpha = np.cumsum(q, axis=1)
        c, s = np.cos(alpha), np.sin(alpha)
        joints = np.zeros((q.shape[0], n, 2))
        for i, length in enumerate(self.link_lengths):
            joints[:, i + 1, 0] = joints[:, i, 0] + length * c[:, i]
            joints[:, i + 1, 1] = joints[:, i, 1] + length * s[:, i]
        tip = joints[:, -1, :] + self.tip_length * np.stack((c[:, -1], s[:, -1]), axis=1)
        H = np.zeros((q.shape[0], n, n))
        for i in range(n):
            cx, cy = self.com[i]
            point = joints[:, i, :] + np.stack(
                (cx * c[:, i] - cy * s[:, i], cx * s[:, i] + cy * c[:, i]), axis=1
            )
            Jc = _point_jacobian(point, joints[:, : i + 1, :])  # N×2×(i+1)
            H[:, : i + 1, : i + 1] += self.masses[i] * np.einsum("nki,nkj->nij", Jc, Jc)
            H[:, : i + 1, : i + 1] += self.izz[i]
        J = _point_jacobian(tip, joints)
        return H, J, tip


def _point_jacobian(point: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Columns z × (point − pⱼ): N×2×k for point N×2 and joint positions N×k×2 [m/rad]."""
    d = point[:, None, :] - joints
    return np.stack((-d[:, :, 1], d[:, :, 0]), axis=1)


# --- batched inverse kinematics -----------------------------------------------------------
def inverse_kinematics_batch(
    geometry: Planar3R, point: np.ndarray, link_angle: np.ndarray, branch: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Planar3R.inverse` for many last-link angles φ [rad] and branches (±1) at once.

    Returns:
        q (N×3) [rad], wrapped like :meth:`Planar3R.inverse`, and a mask of the samples whose
        wrist lies in the 2R annulus (the others hold the clamped, nearest configuration).
    """
    l1, l2, l3 = geometry.lengths
    phi = np.asarray(link_angle, dtype=float)
    sign = np.asarray(branch, dtype=float)
    wx = point[0] - l3 * np.cos(phi)
    wy = point[1] - l3 * np.sin(phi)
    c2 = (wx * wx + wy * wy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    reachable = (c2 <= 1.0 + 1e-12) & (c2 >= -1.0 - 1e-12)
    q2 = sign * np.arccos(np.clip(c2, -1.0, 1.0))
    q1 = np.arctan2(wy, wx) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    q3 = phi - q1 - q2
    return np.stack((_wrap(q1), q2, _wrap(q3)), axis=1), reachable


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap to (−π, π] [rad], elementwise (as :func:`.planar_ik.wrap_angle`)."""
    wrapped = np.remainder(angle + math.pi, 2.0 * math.pi) - math.pi
    return np.where(wrapped <= -math.pi, math.pi, wrapped)


# --- batched indices -----------------------------------------------------------------------
@dataclass(frozen=True)
class IndicesBatch:
    """Configuration indices of N configurations (arrays of length N).

    Attributes:
        a_x: uᵀ A u [1/s] (eq. 35).
        c_x: K_e uᵀ M⁻¹ u [1/s²] (eq. 35).
        effective_mass: 1/(uᵀ M⁻¹ u) [kg].
        effective_mass_locked: uᵀ M u [kg] (eq. 15).
        k_x_over_m_x: (uᵀ K_T u)/(uᵀ M u) [1/s] (eq. 37).
        peak_penetration: peak of eq. 35 for approach speed v₀ [m].
        condition: cond(J H⁻¹ Jᵀ).
    """

    a_x: np.ndarray
    c_x: np.ndarray
    effective_mass: np.ndarray
    effective_mass_locked: np.ndarray
    k_x_over_m_x: np.ndarray
    peak_penetration: np.ndarray
    condition: np.ndarray

    def criterion(self, name: str) -> np.ndarray:
        """The array of criterion ``name`` (a key of :data:`CRITERIA`)."""
        return getattr(self, name)


def _inv2(m: np.ndarray) -> np.ndarray:
    """Inverse of a batch of 2×2 matrices (N×2×2), closed form."""
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    out = np.empty_like(m)
    out[:, 0, 0] = m[:, 1, 1]
    out[:, 1, 1] = m[:, 0, 0]
    out[:, 0, 1] = -m[:, 0, 1]
    out[:, 1, 0] = -m[:, 1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return out / det[:, None, None]


def _condition_sym2(m: np.ndarray) -> np.ndarray:
    """2-norm condition number of a batch of symmetric positive semi-definite 2×2 matrices."""
    mean = 0.5 * (m[:, 0, 0] + m[:, 1, 1])
    radius = np.hypot(0.5 * (m[:, 0, 0] - m[:, 1, 1]), m[:, 0, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = (mean + radius) / (mean - radius)
    return np.where(mean - radius > 0.0, cond, np.inf)


def peak_penetration_batch(a: np.ndarray, c: np.ndarray, v0: float) -> np.ndarray:
    """Peak x of ẍ + a ẋ + c x = 0, x(0) = 0, ẋ(0) = v₀ (eq. 35), elementwise [m].

    The batch form of :func:`.impact_1d.predict_impact` (same regimes and critical band; a test
    compares the two): underdamped x_p = v₀/ω_d e^{−a t_p/2} sin(ω_d t_p) with
    t_p = atan2(2ω_d, a)/ω_d; overdamped x_p = v₀ (e^{r₁t_p} − e^{r₂t_p})/(r₁ − r₂) with
    t_p = ln(r₂/r₁)/(r₁ − r₂); critical x_p = 2 v₀/(a e).

    Args:
        a: a_x ≥ 0 [1/s]; c: c_x > 0 [1/s²]; v0: approach speed ≥ 0 [m/s].
    """
    a = np.asarray(a, dtype=float)
    c = np.asarray(c, dtype=float)
    disc = a * a - 4.0 * c
    critical = np.abs(disc) <= 1e-9 * np.maximum(a * a, 4.0 * c)
    with np.errstate(all="ignore"):
        wd = 0.5 * np.sqrt(np.maximum(-disc, 0.0))
        t_under = np.arctan2(2.0 * wd, a) / wd
        x_under = np.exp(-0.5 * a * t_under) * np.sin(wd * t_under) / wd
        root = np.sqrt(np.maximum(disc, 0.0))
        r1, r2 = 0.5 * (-a + root), 0.5 * (-a - root)
        t_over = np.log(r2 / r1) / (r1 - r2)
        x_over = (np.exp(r1 * t_over) - np.exp(r2 * t_over)) / (r1 - r2)
        x_crit = 2.0 / (a * math.e)
    x = np.where(critical, x_crit, np.where(disc < 0.0, x_under, x_over))
    return v0 * x


def indices_batch(
    H: np.ndarray,
    J: np.ndarray,
    u: np.ndarray,
    kd: np.ndarray,
    *,
    h1: float,
    wall_stiffness: float,
    approach_speed: float,
) -> IndicesBatch:
    """The batch form of eqs. 33–37 and 15 for H (N×n×n) and J (N×2×n) along unit u.

    Uses M⁻¹ = J H⁻¹ Jᵀ (eq. 8), J_H⁺ = H⁻¹ Jᵀ M (eq. 6), A = h1 J H⁻¹ K_D J_H⁺ (eq. 33),
    K_T = (J K_D⁻¹ Jᵀ)⁻¹ (eq. 36). Singular samples give inf/NaN entries and a large condition.

    Args:
        kd: diagonal of K_D [N m s/rad].
        h1: net damping scale; wall_stiffness: K_e [N/m]; approach_speed: v₀ [m/s].
    """
    kd = np.asarray(kd, dtype=float)
    H_inv = np.linalg.inv(H)
    HiJt = H_inv @ np.swapaxes(J, 1, 2)  # N×n×2
    M_inv = J @ HiJt
    M_inv = 0.5 * (M_inv + np.swapaxes(M_inv, 1, 2))
    M = _inv2(M_inv)
    J_H_pinv = HiJt @ M
    A = h1 * (J @ (H_inv * kd[None, None, :]) @ J_H_pinv)
    JKJ = (J / kd[None, None, :]) @ np.swapaxes(J, 1, 2)
    K_T = _inv2(JKJ)
    with np.errstate(divide="ignore", invalid="ignore"):
        minv_uu = np.einsum("i,nij,j->n", u, M_inv, u)
        m_locked = np.einsum("i,nij,j->n", u, M, u)
        a_x = np.einsum("i,nij,j->n", u, A, u)
        c_x = wall_stiffness * minv_uu
        k_over_m = np.einsum("i,nij,j->n", u, K_T, u) / m_locked
        penetration = peak_penetration_batch(np.maximum(a_x, 0.0), c_x, approach_speed)
        m_free = 1.0 / minv_uu
    return IndicesBatch(
        a_x=a_x,
        c_x=c_x,
        effective_mass=m_free,
        effective_mass_locked=m_locked,
        k_x_over_m_x=k_over_m,
        peak_penetration=penetration,
        condition=_condition_sym2(M_inv),
    )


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
        q, reachable = inverse_kinematics_batch(self.geometry, point, link_angle, branch)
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
        point, u = _check_request(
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
        H_inv = np.linalg.inv(H)
        try:
            op = operational_inertia(J, H_inv, max_condition=self.max_condition)
        except SingularConfigurationError as exc:  # pragma: no cover - excluded by the search
            raise PlanningError(str(exc)) from exc
        kd = np.asarray(self.kd)
        a_x = effective_damping(damping_map(J, H_inv, kd, op.J_H_pinv, h1), u)
        c_x = effective_stiffness_ratio(op.M_inv, wall_stiffness, u)
        m_locked = effective_mass_locked(op.M, u)
        k_over_m = damping_to_mass_ratio(cartesian_damping(J, kd), op.M, u)
        prediction = predict_impact(max(a_x, 0.0), c_x, approach_speed)
        model = SampledImpactModel.from_matrices(
            H, J, u, kd, h1=h1, h2=h2, wall_stiffness=wall_stiffness, period=control_period
        )
        linear = model.simulate(approach_speed=approach_speed) if approach_speed > 0 else None
        values = {
            "a_x": a_x,
            "k_x_over_m_x": k_over_m,
            "effective_mass": effective_mass_free(op.M_inv, u),
            "peak_penetration": linear.peak_penetration if linear else 0.0,
        }
        return ImpactPlan(
            q=q,
            dq=op.J_H_pinv @ (approach_speed * u),
            branch=branch,
            link_angle=wrap_angle(phi),
            wall_angle=wrap_angle(phi - math.atan2(u[1], u[0])),
            criterion=criterion,
            criterion_value=float(values[criterion]),
            a_x=a_x,
            c_x=c_x,
            effective_mass=values["effective_mass"],
            effective_mass_locked=m_locked,
            k_x_over_m_x=k_over_m,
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
        link_angle=_wrap(phis),
        branch=branches,
        wall_angle=_wrap(phis - math.atan2(u[1], u[0])),
        a_x=ind.a_x[valid],
        k_x_over_m_x=ind.k_x_over_m_x[valid],
        effective_mass=ind.effective_mass[valid],
        peak_penetration=ind.peak_penetration[valid],
    )
    return ImpactPlan(**{**plan.__dict__, "sweep": sweep})


def _check_request(
    contact_point: np.ndarray,
    wall_normal: np.ndarray,
    criterion: str,
    approach_speed: float,
    h1: float,
    wall_stiffness: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Validate a request; return the planar point and unit impact direction u = −n/|n|.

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
    n = np.asarray(wall_normal, dtype=float).ravel()
    if n.size not in (2, 3) or not np.all(np.isfinite(n)):
        raise PlanningError(f"wall_normal must be finite, got {n.tolist()}")
    # |n| of huge components overflows, of tiny ones underflows: scale by the largest first
    scale = float(np.max(np.abs(n)))
    if scale > 0.0:
        n = n / scale
    norm = float(np.linalg.norm(n)) * scale
    if norm < 1e-9:
        raise PlanningError(f"wall_normal must be non-zero, got {(n * scale).tolist()}")
    if n.size == 3 and abs(n[2]) > PLANE_TOLERANCE * norm:
        raise PlanningError(
            f"wall_normal must lie in the arm's x-y plane (z = 0), got {n.tolist()}"
        )
    p = np.asarray(contact_point, dtype=float).ravel()
    if p.size not in (2, 3) or not np.all(np.isfinite(p)):
        raise PlanningError(f"contact_point must be finite, got {p.tolist()}")
    low, high = REQUEST_RANGES["contact_point"]
    if not np.all((p >= low) & (p <= high)):
        raise PlanningError(
            f"contact_point coordinates must be in [{low:g}, {high:g}] m, got {p.tolist()}"
        )
    if p.size == 3 and abs(p[2]) > PLANE_TOLERANCE:
        raise PlanningError(
            f"contact_point must lie in the arm's x-y plane (z = 0), got z = {p[2]:.6g} m"
        )
    planar_n = n[:2]
    planar_norm = float(np.linalg.norm(planar_n))
    return p[:2].copy(), -planar_n / planar_norm
