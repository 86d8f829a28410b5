"""The one planner entry for every arm: the mechanism that explores the self-motion, by the maths.

For n joints and a d-D task the self-motion of a contact point has r = n − d dimensions
(:func:`self_motion_dimension`). :func:`impact_planner` builds the
:class:`.planner.ImpactPlanner` of an arm with the mechanism :func:`choose_mechanism` picks from
r and the chain's geometry (an explicit predicate, never a caught exception), not from the
arm's name:

- ``closed_form`` — r = 1 with a closed-form self-motion (d = 2, a planar chain of n = 3
  revolute joints: the paper's arm, :func:`.planar_chain.planar_3r`): traced
  exactly, both elbow branches, globally (:mod:`.closed_form_search`; ~20 ms per call on the
  paper arm, where the traced curves take 170–340 ms for the same optimum: bench_planner);
- ``traced`` — r = 1 without one (any other chain of n = d + 1 revolute joints, such as a
  spatial 4R with a 3-D task): its curves traced by continuation, every one the starts reach,
  both ways (:mod:`.traced_self_motion`);
- ``searched`` — r ≥ 2 (the planar 4R's 2, the Panda's 4): searched from many starts along the
  null space (:mod:`.null_space`).

``mechanism=`` forces one where the maths allows it (the tests compare the closed form, their
oracle, with the traced curves on the paper arm). Every mechanism answers a
:meth:`.planner.ImpactPlanner.plan` request with an :class:`.impact_plan.ImpactPlan` that carries
the same indices, the 1-D and the sampled linear predictions and the stability limit of the
sampled loop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..model.planar_chain import PlanarChain, planar_3r, planar_chain_mismatch
from ..model.serial_chain import SerialChain
from .closed_form_search import (
    DEFAULT_CANDIDATES,
    DEFAULT_SAMPLES,
    DEFAULT_TOLERANCE,
    explore_closed_form,
)
from .contact_configuration import LIMIT_MARGIN, search_limits
from .null_space import (
    DEFAULT_ITERATIONS,
    DEFAULT_POLISH,
    DEFAULT_REFINE,
    DEFAULT_STARTS,
    explore_searched,
)
from .plan_request import PLANNING_MAX_CONDITION
from .planner import Explore, ImpactPlanner
from .traced_self_motion import DEFAULT_STEP, DEFAULT_TRACED_STARTS, explore_traced

if TYPE_CHECKING:
    from ..model.arm import ArmModel

#: The mechanisms by name: their function and their default starts per call.
MECHANISMS: dict[str, tuple[Explore, int]] = {
    "closed_form": (explore_closed_form, DEFAULT_STARTS),
    "traced": (explore_traced, DEFAULT_TRACED_STARTS),
    "searched": (explore_searched, DEFAULT_STARTS),
}


def self_motion_dimension(arm: ArmModel) -> int:
    """r = n − d: the dimension of the self-motion of a contact point (1 for the paper's arm)."""
    return arm.n - arm.m


def choose_mechanism(arm: ArmModel, planar: PlanarChain | None, mechanism: str = "") -> str:
    """The mechanism of ``arm`` (see the module): ``mechanism`` when given and possible,
    else the one r and the geometry (``planar``: the arm's 3R closed forms, or None) pick.

    Raises:
        ValueError: the arm is not redundant (r < 1), an unknown mechanism, or one the arm's
            maths does not allow (a closed form without a planar 3R, traced curves for r ≠ 1).
    """
    r = self_motion_dimension(arm)
    if r < 1:
        raise ValueError(f"the arm has {arm.n} joints for {arm.m} task axes: not redundant")
    closed = planar is not None
    chosen = mechanism or ("closed_form" if closed else "traced" if r == 1 else "searched")
    if chosen not in MECHANISMS:
        raise ValueError(f"mechanism must be one of {', '.join(MECHANISMS)}, got {chosen!r}")
    if chosen == "closed_form" and not closed:
        reason = planar_chain_mismatch(arm) or f"{arm.n} joints for a {arm.m}-D task"
        raise ValueError(f"no closed-form self-motion (a planar 3R): {reason}")
    if chosen == "traced" and r != 1:
        raise ValueError(f"the traced self-motion needs r = 1, got r = {r}")
    return chosen


def impact_planner(
    arm: ArmModel,
    kd: np.ndarray,
    *,
    nominal: np.ndarray | None = None,
    samples: int = DEFAULT_SAMPLES,
    tolerance: float = DEFAULT_TOLERANCE,
    starts: int | None = None,
    max_condition: float = PLANNING_MAX_CONDITION,
    mechanism: str = "",
    candidates: int = DEFAULT_CANDIDATES,
    step: float = DEFAULT_STEP,
    refine: int = DEFAULT_REFINE,
    polish: int = DEFAULT_POLISH,
    iterations: int = DEFAULT_ITERATIONS,
    seed: int = 0,
    limit_margin: float | None = None,
) -> ImpactPlanner:
    """The impact planner of ``arm`` with damping diagonal ``kd`` [N m s/rad] (see the module).

    Args:
        nominal: an extra start of a traced or searched self-motion (the arm's nominal
            configuration), clipped into the search's limits.
        samples, tolerance, candidates: grid samples per branch, tolerance on φ [rad] and
            maxima refined of a closed-form self-motion (the tolerance and the candidates are
            also those on the curve parameter [rad] of a traced one).
        starts: starts of a traced or searched one (None: that mechanism's default).
        max_condition: configurations with cond(J H⁻¹ Jᵀ) above it count as singular.
        mechanism: ``closed_form``, ``traced`` or ``searched`` (empty: chosen by the maths).
        step: a traced one's largest step along a curve [rad].
        refine, polish, iterations, seed: a searched one's settings
            (:mod:`.null_space`); the seed also scrambles a traced one's starts.
        limit_margin: distance kept from every joint limit [rad], at most a quarter of a
            joint's range (None: 0 for the closed form, whose grid covers the URDF's range,
            :data:`.contact_configuration.LIMIT_MARGIN` otherwise).

    Raises:
        ValueError: the arm is not redundant, not a chain of revolute joints, a mechanism it
            does not allow, or bad settings.
    """
    planar = planar_3r(arm)
    chosen = choose_mechanism(arm, planar, mechanism)
    chain = SerialChain.from_arm(arm)
    explore, default_starts = MECHANISMS[chosen]
    if limit_margin is None:
        limit_margin = 0.0 if chosen == "closed_form" else LIMIT_MARGIN
    lower, upper = search_limits(arm, limit_margin)
    clipped = None
    if nominal is not None:
        clipped = tuple(float(v) for v in np.clip(np.asarray(nominal, dtype=float), lower, upper))
    return ImpactPlanner(
        arm=arm,
        chain=chain,
        planar=planar,
        mechanism=chosen,
        explore=explore,
        kd=np.asarray(kd, dtype=float),  # type: ignore[arg-type]  # checked into a tuple
        lower_limits=tuple(float(v) for v in lower),
        upper_limits=tuple(float(v) for v in upper),
        max_condition=float(max_condition),
        nominal=clipped,
        samples=int(samples),
        tolerance=float(tolerance),
        candidates=int(candidates),
        starts=default_starts if starts is None else int(starts),
        seed=int(seed),
        step=float(step),
        refine=int(refine),
        polish=int(polish),
        iterations=int(iterations),
    )
