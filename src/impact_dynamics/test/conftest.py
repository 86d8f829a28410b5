"""Fixtures of the impact_dynamics tests: the paper's arm, and the reference indices.

``reference`` gives the indices of eqs. 15 and 33–37 at one configuration computed from the
single-matrix functions (:mod:`impact_dynamics.law.operational`,
:mod:`impact_dynamics.measures.indices`):
the independent values the batch closed forms and the planners' searches are checked against.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from impact_dynamics import (
    ArmModel,
    Kinematics,
    OperationalInertia,
    cartesian_damping,
    damping_map,
    damping_to_mass_ratio,
    effective_damping,
    effective_mass_free,
    effective_mass_locked,
    effective_stiffness_ratio,
    operational_inertia,
    paper,
)
from impact_dynamics.law.operational import SINGULAR_CONDITION


@dataclass(frozen=True)
class ReferenceIndices:
    """The indices at one configuration along u, by the single-matrix functions.

    Attributes:
        op: M⁻¹, M, J_H⁺ and cond(M⁻¹) there (eqs. 6, 8).
        a_x [1/s], c_x [1/s²], effective_mass [kg] (1/(uᵀM⁻¹u)), effective_mass_locked [kg]
            (uᵀ M u), k_x_over_m_x [1/s]: eqs. 15, 35–37.
    """

    op: OperationalInertia
    a_x: float
    c_x: float
    effective_mass: float
    effective_mass_locked: float
    k_x_over_m_x: float


def reference_indices(
    kin: Kinematics,
    u: np.ndarray,
    kd: np.ndarray,
    *,
    h1: float = 1.0,
    wall_stiffness: float = paper.WALL_STIFFNESS,
    max_condition: float = SINGULAR_CONDITION,
) -> ReferenceIndices:
    """The reference indices at ``kin`` (H⁻¹ [1/(kg m²)], J [m/rad]) along unit u, K_D = diag(kd)
    [N m s/rad], K_e = ``wall_stiffness`` [N/m].

    Raises:
        SingularConfigurationError: cond(J H⁻¹ Jᵀ) above ``max_condition``.
    """
    op = operational_inertia(kin.J, kin.H_inv, max_condition=max_condition)
    return ReferenceIndices(
        op=op,
        a_x=effective_damping(damping_map(kin.J, kin.H_inv, kd, op.J_H_pinv, h1), u),
        c_x=effective_stiffness_ratio(op.M_inv, wall_stiffness, u),
        effective_mass=effective_mass_free(op.M_inv, u),
        effective_mass_locked=effective_mass_locked(op.M, u),
        k_x_over_m_x=damping_to_mass_ratio(cartesian_damping(kin.J, kd), op.M, u),
    )


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    """The paper's planar 3R arm (Table 1)."""
    return ArmModel()


@pytest.fixture(scope="session")
def reference() -> Callable[..., ReferenceIndices]:
    """:func:`reference_indices`."""
    return reference_indices
