"""The 1-D model's error split into its causes, by the sampled linear impact model.

Each effect that the paper's eq. 35 drops is switched off in turn on a
:class:`~.sampled_impact.SampledImpactModel`: the hold (``period`` = 0, the continuous law),
the null motion (h2 = 0), the sliding along the wall (the 1-D model itself). The differences of
the predicted peaks, relative to the simulated one, add up to the 1-D model's error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..law.operational import operational_inertia
from ..measures.impact_1d import predict_impact
from .sampled_impact import SampledImpactModel


@dataclass(frozen=True)
class ErrorBudget:
    """Peak penetrations [m] with the linear model's effects switched off one after another.

    Attributes:
        linear: the full linear model (held law, null motion, sliding).
        continuous: the continuous law (period 0): no hold.
        no_null: continuous, h2 = 0: no null motion either (θ̇ stays net, θ̇ = J_H⁺ ẋ).
        one_d: eq. 35: no tangential sliding either (the tip's motion projected on u).

    The differences linear − continuous (hold), continuous − no_null (null motion) and
    no_null − one_d (sliding) add up to linear − one_d; the simulated peak minus ``linear`` is
    what the linearisation itself leaves out (configuration change during the impact,
    Coriolis terms).
    """

    linear: float
    continuous: float
    no_null: float
    one_d: float

    def causes(self, simulated: float) -> dict[str, float]:
        """The 1-D model's error one_d − simulated, split into causes, each relative to the
        simulated peak (the values add up to one_d / simulated − 1)."""
        return {
            "hold": (self.continuous - self.linear) / simulated,
            "null_motion": (self.no_null - self.continuous) / simulated,
            "sliding": (self.one_d - self.no_null) / simulated,
            "nonlinear": (self.linear - simulated) / simulated,
        }


def error_budget(model: SampledImpactModel, approach_speed: float) -> ErrorBudget:
    """The :class:`ErrorBudget` of ``model`` for a net-only approach at ``approach_speed``."""
    op = operational_inertia(model.J, model.H_inv)
    A = model.h1 * (model.J @ model.H_inv @ np.diag(model.kd) @ op.J_H_pinv)
    a_x = float(model.u @ A @ model.u)
    c_x = model.wall_stiffness * float(model.u @ op.M_inv @ model.u)
    dq0 = model.net_approach(approach_speed)
    continuous = model.with_gains(period=0.0)
    return ErrorBudget(
        linear=model.simulate(dq0).peak_penetration,
        continuous=continuous.simulate(dq0).peak_penetration,
        no_null=continuous.with_gains(h2=0.0).simulate(dq0).peak_penetration,
        one_d=predict_impact(max(a_x, 0.0), c_x, approach_speed).peak_penetration,
    )
