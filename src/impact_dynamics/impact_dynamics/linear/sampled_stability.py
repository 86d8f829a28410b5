"""The stability limit on h1 of the sampled (1 kHz) damping loop at a configuration.

In contact the one-period map of the sampled linear impact model is F = E_yy − E_yτ D S
(:meth:`~.sampled_impact.SampledImpactModel.spectral_radius`); the loop is stable while
ρ(F) < 1. :func:`stable_h1_limit` scans h1 and bisects to the first ρ(F) = 1, in contact and in
free motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ..law.operational import operational_inertia
from .sampled_impact import UNSTABLE_RADIUS, SampledImpactModel


@dataclass(frozen=True)
class StabilityLimit:
    """The largest h1 for which the held loop is stable at one configuration.

    Attributes:
        h1_limit: the stability limit on h1 in contact (ρ(F) = 1); ``math.inf`` when stable
            up to the searched maximum.
        h1_limit_free: the same for free flight (θ̇ alone).
        radius: ρ(F) in contact at the model's own h1.
        h1: the model's own h1.
    """

    h1_limit: float
    h1_limit_free: float
    radius: float
    h1: float

    def margin(self, h1: float | None = None) -> float:
        """h1_limit / h1 (the model's h1 by default): > 1 stable, ≤ 1 unstable (inf for 0)."""
        h1 = self.h1 if h1 is None else h1
        return self.h1_limit / h1 if h1 > 0.0 else math.inf


class _HeldLoop:
    """The held loop of ``model`` with h1 left free: what every ρ evaluation of one limit
    shares (made once: the projector P, D's two parts and, in contact, the one matrix
    exponential).

    The held law's generator does not contain D (only the reset τ = −D θ̇ does), so one
    matrix exponential serves every h1; D is linear in h1 (D = h1 P K_D + h2 (I − P) K_D).
    Free flight needs none: with no wall the held torque just adds T H⁻¹ τ to θ̇, so the map of
    θ̇ is I − T H⁻¹ D.
    """

    def __init__(self, model: SampledImpactModel) -> None:
        n = model.n
        kd = np.asarray(model.kd)
        op = operational_inertia(model.J, model.H_inv)
        P = model.J.T @ op.J_H_pinv.T
        self._model = model
        self._D_net, self._D_null = P * kd[None, :], (np.eye(n) - P) * kd[None, :]
        self._E: np.ndarray | None = None

    def radii(self, h1: np.ndarray, contact: bool) -> np.ndarray:
        """ρ of the one-period map for each value of h1 (the rest of the model kept)."""
        model = self._model
        n, T = model.n, model.period
        D = h1[:, None, None] * self._D_net[None] + model.h2 * self._D_null[None]
        if not contact:
            F = np.eye(n)[None] - T * (model.H_inv[None] @ D)
            return np.max(np.abs(np.linalg.eigvals(F)), axis=1)
        if self._E is None:
            self._E = expm(model.generator(True) * T)
        E = self._E
        F = E[None, : n + 1, : n + 1] - E[None, : n + 1, n + 1 :] @ np.concatenate(
            (np.zeros((h1.size, n, 1)), D), axis=2
        )
        return np.max(np.abs(np.linalg.eigvals(F)), axis=1)


#: Grid of the stability scan and points per bisection stage.
_SCAN_POINTS = 48
_SECTION_POINTS = 24


def _first_unstable(loop: _HeldLoop, contact: bool, h1_max: float, tolerance: float) -> float:
    """The smallest h1 on a geometric grid from 1e-3 to ``h1_max`` with ρ > 1, refined by
    sectioning the bracket below it (:data:`_SECTION_POINTS` per stage) to ``tolerance``."""
    grid = np.geomspace(1e-3, h1_max, _SCAN_POINTS)
    bad = np.flatnonzero(loop.radii(grid, contact) > UNSTABLE_RADIUS)
    if bad.size == 0:
        return math.inf
    k = int(bad[0])
    lo, hi = (0.0 if k == 0 else float(grid[k - 1])), float(grid[k])
    while hi - lo > tolerance * hi:
        points = np.linspace(lo, hi, _SECTION_POINTS + 2)[1:-1]
        unstable = np.flatnonzero(loop.radii(points, contact) > UNSTABLE_RADIUS)
        if unstable.size == 0:
            lo = float(points[-1])
        else:
            j = int(unstable[0])
            lo, hi = (lo if j == 0 else float(points[j - 1])), float(points[j])
    return hi


def stable_h1_limit(
    model: SampledImpactModel, *, h1_max: float = 1e4, tolerance: float = 1e-6
) -> StabilityLimit:
    """The h1 at which the held loop of ``model`` (its h2, K_D, wall, period) turns unstable.

    Scans h1 geometrically from 1e-3 to ``h1_max`` for the first spectral radius above 1 and
    refines the bracket to relative ``tolerance``. The continuous law (period 0) is passive: inf.
    """
    if not model.held:
        return StabilityLimit(math.inf, math.inf, model.spectral_radius(True), model.h1)
    loop = _HeldLoop(model)
    return StabilityLimit(
        h1_limit=_first_unstable(loop, True, h1_max, tolerance),
        h1_limit_free=_first_unstable(loop, False, h1_max, tolerance),
        radius=model.spectral_radius(True),
        h1=model.h1,
    )
