"""The planner's criteria, one module each (:class:`.base.Criterion`: a value and its analytic
gradient on a batch of configurations); :data:`CRITERIA` is the registry the request names one
of. A new criterion is one new module here and one line below."""

from .a_x import A_X
from .base import Criterion, GradientTerms
from .effective_mass import EFFECTIVE_MASS
from .k_x_over_m_x import K_X_OVER_M_X
from .max_approach_speed import MAX_APPROACH_SPEED
from .peak_penetration import PEAK_PENETRATION

#: criterion name → criterion, in the order the planner lists them.
CRITERIA: dict[str, Criterion] = {
    c.name: c for c in (A_X, K_X_OVER_M_X, EFFECTIVE_MASS, PEAK_PENETRATION, MAX_APPROACH_SPEED)
}
DEFAULT_CRITERION = A_X.name

__all__ = ["CRITERIA", "DEFAULT_CRITERION", "Criterion", "GradientTerms"]
