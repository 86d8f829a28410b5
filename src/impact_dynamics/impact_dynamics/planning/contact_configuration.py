"""Configurations on the self-motion of a contact point, for any serial arm.

The self-motion of a contact point p is S(p) = {θ : tip(θ) = p, θ within the joint limits}
(paper Section 4.3); it has r = n − m dimensions for n joints and an m-D task. Two moves on it
that the main job makes for every arm:

- :func:`onto_contact_point`: the configuration of S(p) a user without the planner would take,
  the damped least-squares inverse kinematics from a given posture (a no-op for a posture
  already on p, such as the paper's test configuration on its wall);
- :func:`self_motion_neighbours`: the 2r configurations a step away from θ along ± each
  direction of the null space of J (an orthonormal basis), brought back onto p, to check that
  θ is a local optimum of a criterion along every direction of the self-motion.

Pure numpy on :class:`.serial_chain.SerialChain`; angles [rad], lengths [m].
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..model.serial_chain import SerialChain
from .null_space_search import TIP_TOLERANCE, project

if TYPE_CHECKING:
    from ..model.arm import ArmModel

#: Distance kept from every joint limit [rad] (at most a quarter of a joint's range): an impact
#: moves the joints, and a configuration on a limit would leave it.
LIMIT_MARGIN = 0.1


def search_limits(arm: ArmModel, margin: float = LIMIT_MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """The URDF's joint limits moved ``margin`` [rad] inwards (±π for an unlimited joint).

    Raises:
        ValueError: a negative or non-finite margin.
    """
    if not (math.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"limit_margin must be >= 0, got {margin}")
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -math.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, math.pi)
    inset = np.minimum(margin, 0.25 * (upper - lower))
    return lower + inset, upper - inset


def onto_contact_point(
    arm: ArmModel, posture: np.ndarray, point: np.ndarray, *, margin: float = LIMIT_MARGIN
) -> np.ndarray:
    """The inverse kinematics solution onto ``point`` [m] (task axes) from ``posture`` [rad],
    inside the joint limits less ``margin``; ``posture`` itself when its tip is on ``point``.

    Raises:
        ValueError: the posture has the wrong size, or no solution is found from it.
    """
    posture = np.asarray(posture, dtype=float)
    if posture.shape != (arm.n,):
        raise ValueError(f"the posture needs {arm.n} joint angles, got {posture.shape}")
    point = np.asarray(point, dtype=float)
    if float(np.linalg.norm(arm.tip_position(posture) - point)) <= 0.1 * TIP_TOLERANCE:
        return posture.copy()
    q, err = project(SerialChain.from_arm(arm), posture[None], point, *search_limits(arm, margin))
    if not err[0] <= TIP_TOLERANCE:
        raise ValueError(
            f"the inverse kinematics from the posture {np.round(posture, 4).tolist()} rad does "
            f"not reach {point.tolist()} m ({err[0]:.3g} m off)"
        )
    return q[0]


def null_space_basis(J: np.ndarray, tolerance: float = 1e-10) -> np.ndarray:
    """An orthonormal basis of the null space of J (m×n), n×r, from its SVD: the right
    singular vectors of singular values below ``tolerance`` × the largest, and those beyond m."""
    _, s, vt = np.linalg.svd(np.asarray(J, dtype=float))
    rank = int(np.sum(s > tolerance * (s[0] if s.size else 0.0)))
    return vt[rank:].T.copy()


def self_motion_neighbours(
    arm: ArmModel, q: np.ndarray, point: np.ndarray, step: float, *, margin: float = LIMIT_MARGIN
) -> list[tuple[int, int, np.ndarray]]:
    """The configurations of the self-motion of ``point`` a ``step`` [rad] from q along ± each
    null-space direction of J(q), brought back onto the point (inside the planners' limits:
    the URDF's less ``margin``, :func:`search_limits`).

    Returns:
        (direction index k ≥ 1, sign ±1, configuration) for each neighbour the inverse
        kinematics brings back onto the point.
    """
    q = np.asarray(q, dtype=float)
    basis = null_space_basis(arm.jacobian(q))
    lower, upper = search_limits(arm, margin)
    starts = [(k + 1, sign, q + sign * step * basis[:, k]) for k in range(basis.shape[1])
              for sign in (-1, 1)]  # fmt: skip
    if not starts:
        return []
    moved, err = project(
        SerialChain.from_arm(arm),
        np.array([s for _, _, s in starts]),
        np.asarray(point, dtype=float),
        lower,
        upper,
    )
    return [
        (k, sign, moved[i])
        for i, (k, sign, _) in enumerate(starts)
        if err[i] <= TIP_TOLERANCE
    ]
