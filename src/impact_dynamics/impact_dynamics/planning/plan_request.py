"""A planning request: the criteria a planner optimises, the accepted ranges, and their check.

The impact planner (:class:`.planner.ImpactPlanner`, whatever mechanism explores the
self-motion) takes one request (paper Section 4.3, eqs. 33–37): a contact point p [m], the
wall's outward normal n (the impact direction is u = −n/|n|), a criterion, the approach speed
v₀ [m/s], the net damping scale h1 (eq. 18), the wall stiffness K_e [N/m] and an optional force
limit F_max [N]. This module checks such a request (:func:`check_request`,
:func:`checked_force_limit`) into a :class:`PlanRequest`, names what is wrong with it
(:class:`PlanningError`), and scores a batch of candidate configurations for the criterion the
way the closed-form search does (:func:`criterion_score`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..conditions import ImpactConditions
from ..measures.indices import IndicesBatch
from .criteria import CRITERIA, DEFAULT_CRITERION

__all__ = [
    "CRITERIA",
    "DEFAULT_CRITERION",
    "MAX_FORCE_LIMIT",
    "PLANE_TOLERANCE",
    "PLANNING_MAX_CONDITION",
    "REQUEST_RANGES",
    "PlanRequest",
    "PlanningError",
    "check_range",
    "check_request",
    "check_sampled_settings",
    "checked_force_limit",
    "criterion_score",
]

#: Default condition number of J H⁻¹ Jᵀ above which a sample counts as singular.
PLANNING_MAX_CONDITION = 1e4
#: Largest out-of-plane component accepted (relative for the normal, [m] for the point).
PLANE_TOLERANCE = 1e-6
#: Accepted ranges of a request's numbers (inclusive). Far beyond any real impact, and narrow
#: enough that nothing in the search or the sampled model overflows or runs without end: a
#: request outside them is refused by name (measured: h2 = 1e308 and control_period = 1e308
#: overflowed the matrix exponential, control_period = 5e-324 the count of periods; 1e-6 s took
#: 8.8 s to answer, 1e-5 s 0.9 s; a force_limit of 5e-324 N gave a safe speed of 0).
REQUEST_RANGES: dict[str, tuple[float, float]] = {
    "approach_speed": (0.0, 100.0),  # [m/s]
    "h1": (1e-6, 1e3),
    "wall_stiffness": (1.0, 1e10),  # [N/m]
    "contact_point": (-1e6, 1e6),  # [m], each coordinate
    "h2": (0.0, 1e3),
    "control_period": (1e-5, 1.0),  # [s]; or exactly 0 (the continuous law)
    "force_limit": (1e-6, 1e7),  # [N] (NaN: none asked)
}
#: Largest force limit accepted [N].
MAX_FORCE_LIMIT = REQUEST_RANGES["force_limit"][1]


class PlanningError(ValueError):
    """The request cannot be planned; the message says which input is wrong and why."""


@dataclass(frozen=True)
class PlanRequest:
    """A checked request.

    Attributes:
        point: the contact point in the task axes (m values) [m].
        u: the unit impact direction −n/|n| (m values).
        criterion: a key of :data:`CRITERIA` (never empty).
        conditions: the impact's conditions: h1 (eq. 18), K_e [N/m] and v₀ [m/s] of the
            indices, and the controller as it runs (K_D, h2, the period, the gate, the torque
            limits, the arm's gravity) for the sampled prediction.
    """

    point: np.ndarray
    u: np.ndarray
    criterion: str
    conditions: ImpactConditions


def criterion_score(ind: IndicesBatch, valid: np.ndarray, criterion: str) -> np.ndarray:
    """The criterion of each configuration signed so that larger is better; −inf where invalid."""
    ranked = CRITERIA[CRITERIA[criterion].ranking]
    return np.where(valid, ranked.sense * ind.criterion(ranked.name), -np.inf)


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
        check_range(name, value)
    sizes = "2 or 3" if dims == 2 else "3 (a spatial arm: 3-D)"
    n = given = np.asarray(wall_normal, dtype=float).ravel()
    if n.size not in (dims, 3) or not np.all(np.isfinite(n)):
        raise PlanningError(f"wall_normal must be finite, {sizes} numbers, got {n.tolist()}")
    # |n| of huge components overflows, of tiny ones underflows: scale by the largest first
    scale = float(np.max(np.abs(n)))
    n = n / scale if scale > 0.0 else n
    if float(np.linalg.norm(n)) * scale < 1e-9:
        raise PlanningError(f"wall_normal must be non-zero, got {given.tolist()}")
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
                f"wall_normal must lie in the arm's x-y plane (z = 0), got {given.tolist()}"
            )
        if p.size == 3 and abs(p[2]) > PLANE_TOLERANCE:
            raise PlanningError(
                f"contact_point must lie in the arm's x-y plane (z = 0), got z = {p[2]:.6g} m"
            )
        n, p = n[:2], p[:2]
    return p.copy(), -n / float(np.linalg.norm(n))


def check_range(name: str, value: float, *, zero: bool = False) -> None:
    """Check a request's number ``name`` against :data:`REQUEST_RANGES` (``zero``: exactly 0
    is accepted too).

    Raises:
        PlanningError: a non-finite value, or one outside the range, naming the field.
    """
    if not math.isfinite(value):
        raise PlanningError(f"{name} must be finite, got {value!r}")
    low, high = REQUEST_RANGES[name]
    if not (low <= value <= high or (zero and value == 0.0)):
        either = "0 or " if zero else ""
        raise PlanningError(f"{name} must be {either}in [{low:g}, {high:g}], got {value!r}")


def check_sampled_settings(h2: float, control_period: float) -> None:
    """Check a request's settings of the sampled linear model: h2 (eq. 19) and the
    controller's period [s] (0: the continuous law), both in :data:`REQUEST_RANGES`.

    Raises:
        PlanningError: naming the bad value.
    """
    check_range("h2", h2)
    check_range("control_period", control_period, zero=True)


def checked_force_limit(force_limit: float, body_mass: float, criterion: str) -> bool:
    """Whether a request asks for a safe speed (a force limit F_max [N], not NaN).

    Raises:
        PlanningError: a limit outside ``REQUEST_RANGES["force_limit"]`` (1e-6 to 1e7 N), a
            body mass [kg] not > 0 (+inf: a fixed wall), or ``max_approach_speed`` without a
            limit.
    """
    if math.isnan(force_limit):
        if CRITERIA[criterion].needs_force_limit:
            raise PlanningError(f"criterion {criterion} needs force_limit [N] (> 0)")
        return False
    check_range("force_limit", force_limit)
    if not body_mass > 0.0:
        raise PlanningError(f"body_mass must be > 0 kg (inf: a fixed wall), got {body_mass!r}")
    return True
