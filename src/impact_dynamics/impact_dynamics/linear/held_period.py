"""One held control period of the path model (:mod:`.path_impact`): the affine flow
ż = G_k z, z = (δθ, θ̇, 1), linearised about the period's start (θ_k, θ̇_k) with the held torque,
free and in contact, and its exact solution expm(G_k σ) z, each computed when first needed.

Units: θ [rad], θ̇ [rad/s], x [m], times [s].
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.linalg import expm

from ..model.arm import Kinematics


class PeriodGenerators(dict[bool, np.ndarray]):
    """G_k free (False) and in contact (True) of one period, each computed on first look-up
    (:meth:`.path_impact.PathImpactModel.period_generators`; ``model`` is that model: its arm,
    K_e)."""

    def __init__(
        self,
        model: Any,
        q: np.ndarray,
        dq: np.ndarray,
        tau: np.ndarray,
        kin: Kinematics,
        c: np.ndarray,
        x_k: float,
    ) -> None:
        super().__init__()
        self._model, self._q, self._dq, self._tau = model, q, dq, tau
        self._kin, self._c, self._x_k = kin, c, x_k

    def __missing__(self, contact: bool) -> np.ndarray:
        made = self[contact] = self._generator(bool(contact))
        return made

    def _generator(self, contact: bool) -> np.ndarray:
        model, q, dq, tau = self._model, self._q, self._dq, self._tau
        arm, n, c = model.arm, model.arm.n, self._c
        wall = -model.conditions.wall_stiffness * self._x_k * c if contact else np.zeros(n)
        a_q, a_v, _ = pin.computeABADerivatives(arm.model, arm.data, q, dq, tau + wall)
        a_q, a_v = np.array(a_q), np.array(a_v)
        acc = np.array(pin.aba(arm.model, arm.data, q, dq, tau + wall))
        if contact:
            a_q = a_q - model.conditions.wall_stiffness * np.outer(self._kin.H_inv @ c, c)
        G = np.zeros((2 * n + 1, 2 * n + 1))
        G[:n, n : 2 * n] = np.eye(n)
        G[n : 2 * n, :n] = a_q
        G[n : 2 * n, n : 2 * n] = a_v
        G[n : 2 * n, 2 * n] = acc - a_v @ dq
        return G


class PeriodSteps(dict[bool, np.ndarray]):
    """expm(G_k h) of one period, free and in contact, each computed on first look-up."""

    def __init__(self, generators: Mapping[bool, np.ndarray], h: float) -> None:
        super().__init__()
        self._generators, self._h = generators, h

    def __missing__(self, inside: bool) -> np.ndarray:
        step = self[inside] = expm(self._generators[inside] * self._h)
        return step


@dataclass(frozen=True)
class HeldPeriod:
    """One held period of the path model: G_k free and in contact, c = uᵀ J(θ_k) [m/rad],
    x_k [m], the substep h [s] and n; z = (δθ, θ̇, 1) as in the module docstring."""

    generators: Mapping[bool, np.ndarray]
    c: np.ndarray
    x_k: float
    h: float
    n: int

    def observe(self, z: np.ndarray) -> tuple[float, float]:
        """x [m] and ẋ [m/s] at z."""
        n = self.n
        return self.x_k + float(self.c @ z[:n]), float(self.c @ z[n : 2 * n])

    def advance(self, z: np.ndarray, inside: bool, sigma: float) -> np.ndarray:
        """z after σ [s], in contact (``inside``) or free: expm(G σ) z."""
        return expm(self.generators[inside] * sigma) @ z

    def find(self, z: np.ndarray, inside: bool, which: int) -> float:
        """σ ∈ (0, h] [s] where x (``which`` 0) or ẋ (1) crosses zero from z."""
        from scipy.optimize import brentq  # lazily, as in .sampled_simulation

        return brentq(
            lambda sigma: self.observe(self.advance(z, inside, sigma))[which],
            0.0,
            self.h,
            xtol=1e-16,
        )
