"""The fastest approach that keeps the impact force under a limit (ISO/TS 15066's power and force
limiting, answered with the sampled model of the controller as it runs, not with mass alone).

At a contact configuration, the predicted peak force F(v) of the impact at approach speed v
[m/s] along u is the path model's (:class:`.path_impact.PathImpactModel`: the gate, the torque
saturation, the held gravity compensation, the wall K_e). Linear dynamics give F ∝ v, so one
prediction at a reference speed v₀ gives v_max = v₀ F_max / F(v₀); the model checks that the
force at that speed is F_max to :data:`PROPORTIONAL`. Where it is not (the torque limits cut the
held damping at the larger speed, or the detection threshold matters), v_max is found by a root
search on F(v) = F_max, and the answer says so (``searched``).

The approach and the impact must keep every joint within its speed limit: the path model's
largest |θ̇_i| from the approach (θ̇ = J_H⁺ v u, eq. 30) through the impact, over θ̇_max,i, grows
with v too, and the answer is the largest v that keeps both that ratio ≤ 1 and the force
≤ F_max, saying which binds (the Panda's 2.2–2.6 rad/s joints bind near 0.1–0.2 m/s in the
a_x postures of its table, long before a hand's 280 N; the impact itself can push a wrist
joint past its limit where the approach alone does not).

The baseline beside it is ISO/TS 15066's two-body energy model (Annex A): the arm's effective
mass along u, m_u = 1/(uᵀ M⁻¹ u) (what a frictionless contact feels), and the body region's mass
m_b form the reduced mass μ = m_u m_b / (m_u + m_b) (μ = m_u for a fixed wall, m_b = ∞); the
transferred energy ½ μ v² equals the spring's F²/(2k), so v = F_max / sqrt(μ k).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .path_impact import PathImpact, PathImpactModel

#: Relative agreement of F(v₀ F_max / F(v₀)) with F_max below which F counts as ∝ v.
PROPORTIONAL = 1e-3
#: Relative tolerance of the searched speed.
SPEED_TOLERANCE = 1e-6
#: Largest speed searched [m/s] (the planner's request range).
MAX_SPEED = 100.0


@dataclass(frozen=True)
class SafeSpeed:
    """The largest approach speed whose predicted peak force stays at most the limit.

    Attributes:
        speed: v_max [m/s]: the smaller of the force's speed and the joint speed limit.
        peak_force: the predicted peak force at v_max [N].
        searched: the force is not proportional to the speed here: its speed was searched.
        predictions: path-model impacts computed.
        force_speed: the speed at which the predicted peak force reaches the limit [m/s]
            (inf when none up to :data:`MAX_SPEED` does; beyond the joints' bound an estimate
            in proportion to the speed, not simulated past what the arm can do).
        joint_speed_limit: the speed at which a joint reaches its speed limit in the approach
            or the impact [m/s] (inf without limits).
    """

    speed: float
    peak_force: float
    searched: bool
    predictions: int
    force_speed: float = math.nan
    joint_speed_limit: float = math.inf

    @property
    def limited_by(self) -> str:
        """``force_limit`` or ``joint_speed``: which bound v_max is."""
        return "joint_speed" if self.joint_speed_limit < self.force_speed else "force_limit"


def effective_mass_speed(
    effective_mass: float, stiffness: float, force_limit: float, body_mass: float = math.inf
) -> float:
    """ISO/TS 15066's speed v = F_max / sqrt(μ k) [m/s] for the arm's effective mass m_u [kg],
    the contact's stiffness k [N/m], the force limit [N] and the body region's mass [kg]
    (inf: a fixed wall, μ = m_u)."""
    if not (effective_mass > 0 and stiffness > 0 and force_limit > 0 and body_mass > 0):
        raise ValueError("effective mass, stiffness, force limit and body mass must be > 0")
    mu = (
        effective_mass
        if math.isinf(body_mass)
        else (effective_mass * body_mass / (effective_mass + body_mass))
    )
    return force_limit / math.sqrt(mu * stiffness)


def max_approach_speed(
    model: PathImpactModel, force_limit: float, reference_speed: float
) -> SafeSpeed:
    """v_max of ``model``'s contact configuration for ``force_limit`` F_max [N] (see the module),
    starting from the prediction at ``reference_speed`` v₀ [m/s], within the arm's joint speed
    limits through the approach and the impact.

    Raises:
        ValueError: F_max or v₀ not finite and > 0, or the model refuses the impact.
    """
    if not (math.isfinite(force_limit) and force_limit > 0.0):
        raise ValueError(f"force_limit must be finite and > 0 N, got {force_limit!r}")
    if not (math.isfinite(reference_speed) and reference_speed > 0.0):
        raise ValueError(f"reference_speed must be finite and > 0 m/s, got {reference_speed!r}")
    limits = np.asarray(model.arm.velocity_limits, dtype=float)
    limits = np.where(np.isfinite(limits) & (limits > 0.0), limits, np.inf)
    cache: dict[float, PathImpact] = {}

    def impact(v: float) -> PathImpact:
        if v not in cache:
            cache[v] = model.simulate(approach_speed=v)
        return cache[v]

    def force(v: float) -> float:
        return impact(v).impact.peak_force / force_limit

    def joints(v: float) -> float:
        rates = impact(v).peak_joint_rates
        return float(np.max(rates / limits)) if rates is not None else 0.0

    # the joints first: beyond their bound the arm cannot go, and the model need not either
    finite = bool(np.isfinite(limits).any())
    joint_speed = _largest_speed(joints, reference_speed)[0] if finite else math.inf
    if math.isfinite(joint_speed) and force(joint_speed) <= 1.0:
        # the force stays under the limit up to the joints' bound: its own speed lies beyond,
        # estimated in proportion (not simulated past what the arm can do)
        force_speed, searched = joint_speed / force(joint_speed), False
    else:
        force_speed, searched = _largest_speed(force, reference_speed)
    speed = min(force_speed, joint_speed)
    peak = impact(speed).impact.peak_force if math.isfinite(speed) else math.inf
    return SafeSpeed(speed, peak, searched, len(cache), force_speed, joint_speed)


def _largest_speed(ratio: Callable[[float], float], reference: float) -> tuple[float, bool]:
    """The speed v [m/s] where ``ratio(v)`` (growing with v) reaches 1, from its value at the
    ``reference`` speed, and whether it had to be searched (not ∝ v to :data:`PROPORTIONAL`);
    inf when no speed up to :data:`MAX_SPEED` reaches 1."""
    r0 = ratio(reference)
    if not r0 > 0.0:
        return math.inf, False
    guess = min(reference / r0, MAX_SPEED)
    r1 = ratio(guess)
    if abs(r1 - 1.0) <= PROPORTIONAL:
        return guess, False
    # bracket ratio(v) = 1 around the guess, then search it
    lo, hi = (None, guess) if r1 > 1.0 else (guess, None)
    v = guess
    while lo is None:
        v *= 0.8
        if ratio(v) <= 1.0:
            lo = v
        else:
            hi = v
    v = guess
    while hi is None:
        v = min(v * 1.25, MAX_SPEED)
        if ratio(v) > 1.0:
            hi = v
        elif v >= MAX_SPEED:
            return math.inf, True
        else:
            lo = v
    from scipy.optimize import brentq  # lazily, as in .sampled_simulation

    return float(brentq(lambda x: ratio(x) - 1.0, lo, hi, xtol=SPEED_TOLERANCE * lo)), True
