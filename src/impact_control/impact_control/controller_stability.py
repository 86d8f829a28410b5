"""The controller's check of its own sampled loop: the largest stable h1 at the arm's current
configuration, for the ``impact_controller`` node (no rclpy).

The torque is held for a control period T, and beyond some h1 the 1 kHz loop is unstable: the
spectral radius of the one-period map of the linear impact model
(:class:`impact_dynamics.linear.sampled_impact.SampledImpactModel`, eqs. 16–20 held over T)
reaches 1
(:func:`impact_dynamics.linear.sampled_stability.stable_h1_limit`; h1 ≈ 32.6 at the paper's
configuration). The node computes that limit at the last state's configuration every second and
on every gain change, publishes it with the margin h1_limit / h1 in
``/impact_controller/state``, and **warns** (it does not refuse) when h1 is beyond it: the limit
depends on the configuration, which changes while the arm moves, and on the wall's stiffness
K_e [N/m], which the controller only assumes (parameter ``wall_stiffness``); refusing a gain on
that basis would refuse valid gains for a softer wall, and a deliberate run beyond the limit is
how the main job shows it.
"""

from __future__ import annotations

import math

import numpy as np

from impact_dynamics import ArmModel
from impact_dynamics.linear.sampled_impact import SampledImpactModel
from impact_dynamics.linear.sampled_stability import stable_h1_limit

from .law import ImpactControlLaw

#: The periodic check reuses the last limit while no joint moved more than this [rad].
STABILITY_REUSE_ANGLE = 1e-3


class SampledLoopCheck:
    """The h1 limit of the sampled loop at a configuration, recomputed only when needed.

    Args:
        arm: the controlled arm.
        wall_stiffness: K_e [N/m] assumed for the wall.
        control_period: the period T [s] over which the torque is held.

    Attributes:
        h1_limit: the last computed limit (NaN before the first, or at a singular
            configuration).
        wall_stiffness, control_period: as above; set them on a parameter change, then call
            :meth:`update` with ``force``.
    """

    def __init__(self, arm: ArmModel, wall_stiffness: float, control_period: float) -> None:
        self.arm = arm
        self.wall_stiffness = float(wall_stiffness)
        self.control_period = float(control_period)
        self.h1_limit = math.nan
        self._checked_q: np.ndarray | None = None

    def update(
        self,
        q: np.ndarray,
        law: ImpactControlLaw,
        normal: tuple[float, ...],
        *,
        force: bool = False,
    ) -> str | None:
        """Recompute :attr:`h1_limit` at θ = ``q`` [rad] for the law's gains and the wall's
        outward ``normal``; the warning to log when h1 is beyond it, else None.

        The limit costs a few ms (a bisection of matrix exponentials) on the thread that serves
        the 1 kHz loop, so it is skipped (None, the limit kept) while the configuration stayed
        within :data:`STABILITY_REUSE_ANGLE` of the last one and the inputs did not change
        (``force``: a gain change)."""
        checked = self._checked_q
        if (
            not force
            and checked is not None
            and float(np.max(np.abs(q - checked))) < STABILITY_REUSE_ANGLE
        ):
            return None
        self._checked_q = q.copy()
        try:
            model = SampledImpactModel.from_arm(
                self.arm,
                q,
                tuple(-v for v in normal),
                law.kd,
                h1=law.h1,
                h2=law.h2,
                wall_stiffness=self.wall_stiffness,
                period=self.control_period,
            )
            self.h1_limit = stable_h1_limit(model, tolerance=1e-4).h1_limit
        except ValueError:  # singular configuration: no limit to state
            self.h1_limit = math.nan
            return None
        if law.h1 > self.h1_limit:
            return (
                f"h1 = {law.h1:g} is beyond the stable limit {self.h1_limit:.4g} of the "
                f"sampled loop here (control_period {self.control_period:g} s, wall_stiffness "
                f"{self.wall_stiffness:g} N/m, h2 = {law.h2:g}): in contact the held torque "
                "makes the loop oscillate and grow"
            )
        return None
