"""A planning request: the criteria a planner optimises, the accepted ranges, and their check.

Both impact planners (:mod:`.self_motion` for the paper's planar 3R arm, :mod:`.null_space` for
any serial arm) take the same request (paper Section 4.3, eqs. 33–37): a contact point p [m], the
wall's outward normal n (the impact direction is u = −n/|n|), a criterion, the approach speed
v₀ [m/s], the net damping scale h1 (eq. 18) and the wall stiffness K_e [N/m]. This module checks
such a request (:func:`check_request`), names what is wrong with it (:class:`PlanningError`), and
scores a batch of candidate configurations for the criterion the way both planners search
(:func:`criterion_score`).
"""

from __future__ import annotations

import math

import numpy as np

from ..measures.indices import IndicesBatch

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
#: Largest out-of-plane component accepted (relative for the normal, [m] for the point).
PLANE_TOLERANCE = 1e-6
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


def criterion_score(ind: IndicesBatch, valid: np.ndarray, criterion: str) -> np.ndarray:
    """The criterion of each configuration signed so that larger is better; −inf where invalid."""
    return np.where(valid, CRITERIA[criterion] * ind.criterion(criterion), -np.inf)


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


def check_sampled_settings(h2: float, control_period: float) -> None:
    """Check a request's settings of the sampled linear model: h2 (eq. 19) and the
    controller's period [s], both finite and ≥ 0.

    Raises:
        PlanningError: naming the bad value.
    """
    for name, value in (("h2", h2), ("control_period", control_period)):
        if not (math.isfinite(value) and value >= 0.0):
            raise PlanningError(f"{name} must be finite and >= 0, got {value!r}")
