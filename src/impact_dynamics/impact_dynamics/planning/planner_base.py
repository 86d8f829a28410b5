"""What both impact planners share: one ``plan`` entry over a checked request, and their settings.

An impact planner (paper Section 4.3) answers a request — contact point p [m], wall normal n,
criterion, approach speed v₀ [m/s], h1 (eq. 18), wall stiffness K_e [N/m] — with the
configuration on the self-motion of p best for the criterion (eqs. 33–37).
:class:`ContactPlanner` checks the request once (:func:`.plan_request.check_request`) into a
:class:`PlanRequest` and hands it to the planner's own search:
:class:`.self_motion.SelfMotionPlanner` (a self-motion of one dimension with a closed form,
traced) and :class:`.null_space.NullSpacePlanner` (any serial arm, a many-start search along
the null space); :func:`.planner_choice.impact_planner` picks one by the self-motion's
dimension.
It also holds the settings both have: K_D, the search's joint limits and the singularity limit,
and the candidate rule they judge samples by (:meth:`ContactPlanner.admissible`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, fields, replace
from typing import Any, Self

import numpy as np

from ..measures.indices import ImpactConditions
from ..model import paper
from .impact_plan import ImpactPlan
from .plan_request import DEFAULT_CRITERION, PLANNING_MAX_CONDITION, check_request


@dataclass(frozen=True)
class PlanRequest:
    """A checked request.

    Attributes:
        point: the contact point in the task axes (m values) [m].
        u: the unit impact direction −n/|n| (m values).
        criterion: a key of :data:`.plan_request.CRITERIA` (never empty).
        conditions: h1 (eq. 18), K_e [N/m] and v₀ [m/s].
    """

    point: np.ndarray
    u: np.ndarray
    criterion: str
    conditions: ImpactConditions


@dataclass(frozen=True, kw_only=True)
class ContactPlanner(ABC):
    """Base of the impact planners: the request entry and the shared settings.

    Attributes:
        kd: diagonal of K_D [N m s/rad].
        lower_limits, upper_limits: joint limits of the search [rad].
        max_condition: configurations with cond(J H⁻¹ Jᵀ) above it count as singular.
    """

    kd: tuple[float, ...]
    lower_limits: tuple[float, ...]
    upper_limits: tuple[float, ...]
    max_condition: float = PLANNING_MAX_CONDITION

    @property
    def dims(self) -> int:
        """Task dimension m (2: planar, 3: spatial)."""
        return 2

    def plan(
        self,
        contact_point: np.ndarray,
        wall_normal: np.ndarray,
        *,
        criterion: str = DEFAULT_CRITERION,
        approach_speed: float = paper.APPROACH_SPEED,
        h1: float = paper.H1,
        wall_stiffness: float = paper.WALL_STIFFNESS,
        return_sweep: bool = False,
        **options: float | None,
    ) -> ImpactPlan:
        """The configuration on the self-motion of ``contact_point`` best for ``criterion``.

        Args:
            contact_point: the point the tip touches [m]: (x, y) or (x, y, z≈0) for a planar
                arm, (x, y, z) for a spatial one.
            wall_normal: the wall's outward normal n (toward the arm), any length > 0 (in the
                x–y plane for a planar arm); the impact direction is u = −n/|n|.
            criterion: a key of :data:`.plan_request.CRITERIA` ("" means ``a_x``).
            approach_speed: v₀ ≥ 0 along u [m/s].
            h1: net damping scale > 0 (eq. 18).
            wall_stiffness: K_e > 0 [N/m]. (The defaults are the paper's, :mod:`.paper`.)
            return_sweep: include the searched samples in the answer (:attr:`ImpactPlan.sweep`).
            options: the planner's own (see its :meth:`_search`).

        Raises:
            PlanningError: bad input, an unreachable point, or no valid configuration.
        """
        point, u = check_request(
            contact_point, wall_normal, criterion, approach_speed, h1, wall_stiffness, self.dims
        )
        request = PlanRequest(
            point=point,
            u=u,
            criterion=criterion or DEFAULT_CRITERION,
            conditions=ImpactConditions(h1, wall_stiffness, approach_speed),
        )
        return self._search(request, return_sweep, **options)

    @abstractmethod
    def _search(
        self, request: PlanRequest, return_sweep: bool, **options: float | None
    ) -> ImpactPlan:
        """The planner's search for a checked request."""

    def with_settings(self, **values: Any) -> Self:
        """This planner with those of ``values`` that are its settings changed (``kd``,
        ``max_condition`` for every planner; ``samples``, ``tolerance``, ``starts``, … for the
        one that has them); the others are ignored."""
        own = {f.name for f in fields(self)}
        return replace(self, **{k: v for k, v in values.items() if k in own})

    def admissible(self, q: np.ndarray, condition: np.ndarray) -> np.ndarray:
        """Rows of q (N×n) [rad] inside the search's joint limits whose cond(J H⁻¹ Jᵀ)
        (``condition``, N) is at most ``max_condition``: the candidates before the indices'
        finiteness (:meth:`.IndicesBatch.finite`)."""
        lower, upper = np.asarray(self.lower_limits), np.asarray(self.upper_limits)
        inside = np.all((q >= lower) & (q <= upper), axis=1)
        return inside & (condition <= self.max_condition)

    @staticmethod
    def _checked_kd(kd: np.ndarray, n: int) -> tuple[float, ...]:
        """K_D's diagonal as n floats [N m s/rad].

        Raises:
            ValueError: not n finite values > 0.
        """
        kd_arr = np.asarray(kd, dtype=float)
        if kd_arr.shape != (n,) or not np.all(np.isfinite(kd_arr)) or np.any(kd_arr <= 0):
            raise ValueError(f"kd must be {n} finite values > 0, got {kd!r}")
        return tuple(float(k) for k in kd_arr)

    @staticmethod
    def _check_max_condition(max_condition: float) -> None:
        if not max_condition > 1.0:
            raise ValueError(f"max_condition must be > 1, got {max_condition}")
