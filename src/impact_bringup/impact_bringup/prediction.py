"""What the main job and the study predict for an impact before it runs, for any arm: the
indices and the paper's 1-D model (eq. 35), the sampled linear model (linearised at every
period along its path, for the controller as it runs: its gate, torque saturation and gravity
compensation) with the 1-D model's error split into causes, and the stability limit of the
sampled loop (which decides whether an h1 is run). Built from one record of the impact's
conditions (:class:`impact_dynamics.conditions.ImpactConditions`), not from a job's options.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from impact_dynamics import ArmModel, ImpactConditions, predict_impact
from impact_dynamics.linear.error_budget import ErrorBudget, error_budget
from impact_dynamics.linear.path_impact import PathImpactModel
from impact_dynamics.linear.safe_speed import SafeSpeed, effective_mass_speed, max_approach_speed
from impact_dynamics.linear.sampled_impact import SampledImpactModel
from impact_dynamics.linear.sampled_stability import StabilityLimit, stable_h1_limit
from impact_dynamics.measures.indices import configuration_indices


class ImpactPredictor:
    """The predictions of one job's or one study's impacts: its arm, wall normal n, the
    impact's conditions (the one record: the wall, the approach and the controller as it runs;
    h1 and h2 are given per impact) and the window it records.

    Args:
        arm: the arm (given another gravity than the conditions', a copy under theirs is used).
        normal: the wall's outward unit normal (task axes).
        conditions: :class:`~impact_dynamics.conditions.ImpactConditions` (they must give K_D;
            ``torque_limit`` None: the arm's effort limits, the limits the job and the study
            give the controller).
        window: the simulated window after each reset [s] (the model follows all of it).
    """

    def __init__(
        self, arm: ArmModel, normal: np.ndarray, conditions: ImpactConditions, window: float
    ) -> None:
        if conditions.kd is None:
            raise ValueError("the predictions need the conditions' K_D")
        if not np.array_equal(arm.model.gravity.linear, conditions.gravity):
            arm = arm.with_gravity(conditions.gravity)
        if conditions.torque_limit is None:
            conditions = conditions.with_values(torque_limit=arm.effort_limits)
        self.arm = arm
        self.normal = normal
        self.base = conditions
        self.window = float(window)

    def indices(
        self, q: np.ndarray, h1: float, approach_speed: float | None = None
    ) -> tuple[dict[str, float], dict[str, float]]:
        """Indices at q along u = −n and eq. 35's prediction (Pinocchio H and J) at the base's
        approach speed, or ``approach_speed`` [m/s]."""
        k = self.arm.kinematics(q)
        conditions = self.base.with_values(h1=float(h1))
        kd = self.base.kd
        indices = configuration_indices(k.H, k.J, -self.normal, kd, conditions).as_dict()
        try:
            predicted = self.one_d_prediction(
                max(indices["a_x"], 0.0), indices["c_x"], approach_speed
            )
        except ValueError as exc:
            predicted = {"error": str(exc)}
        return indices, predicted

    def one_d_prediction(
        self, a_x: float, c_x: float, approach_speed: float | None = None
    ) -> dict[str, Any]:
        """Eq. 35's impact at ``approach_speed`` [m/s] (or the base's) on the wall, from a_x
        [1/s] and c_x [1/s²]: peak penetration [m], time to peak and separation time [s] (None
        when the tip never leaves), peak force [N] and the regime.

        Raises:
            ValueError: the model refuses a_x or c_x (:func:`impact_dynamics.predict_impact`).
        """
        speed = self.base.approach_speed if approach_speed is None else approach_speed
        pred = predict_impact(a_x, c_x, speed)
        return {
            "peak_penetration": pred.peak_penetration,
            "time_to_peak": pred.time_to_peak,
            "separation_time": pred.separation_time
            if math.isfinite(pred.separation_time)
            else None,
            "peak_force": pred.peak_force(self.base.wall_stiffness),
            "regime": pred.regime,
        }

    def linear_model(self, q: np.ndarray, h1: float, h2: float) -> SampledImpactModel:
        """The sampled linear impact model at q for the wall, K_D and control period."""
        return SampledImpactModel.from_arm(self.arm, q, -self.normal, **self._gains(h1, h2))

    def conditions(self, h1: float, h2: float, activation: str | None = None) -> ImpactConditions:
        """The impact's conditions at h1, h2 (``activation``: another gate than the base's)."""
        values: dict[str, Any] = {"h1": float(h1), "h2": float(h2)}
        if activation:
            values["activation"] = activation
        return self.base.with_values(**values)

    def path_model(
        self, q: np.ndarray, h1: float, h2: float, activation: str | None = None
    ) -> PathImpactModel:
        """The sampled model linearised at every period along its path from q, for the
        controller as it runs (:meth:`conditions`: its gate, torque limits and gravity
        compensation; ``activation``: another gate than the base's)."""
        return PathImpactModel.for_conditions(
            self.arm, q, -self.normal, self.conditions(h1, h2, activation)
        )

    def _gains(self, h1: float, h2: float) -> dict[str, Any]:
        """Both models' law and wall: K_D [N m s/rad], h1, h2, K_e [N/m], the period T [s]."""
        base = self.base
        return {
            "kd": base.kd,
            "h1": h1,
            "h2": h2,
            "wall_stiffness": base.wall_stiffness,
            "period": base.control_period,
        }

    def linear_prediction(
        self, q: np.ndarray, h1: float, h2: float, simulated_peak: float
    ) -> tuple[dict[str, Any], dict[str, float]]:
        """The linear model's prediction at q (:meth:`path_prediction`) and the 1-D model's
        error split into causes relative to ``simulated_peak`` (:func:`with_causes`)."""
        return with_causes(self.path_prediction(q, h1, h2), simulated_peak)

    def path_prediction(
        self,
        q: np.ndarray,
        h1: float,
        h2: float,
        activation: str | None = None,
        approach_speed: float | None = None,
    ) -> tuple[dict[str, Any], ErrorBudget | None]:
        """The linear model's prediction at q (:meth:`path_model`: linearised at every period,
        the held torque saturated as by the controller) and the error budget of the model
        linearised once at q (:class:`~impact_dynamics.linear.error_budget.ErrorBudget`); what
        the impact's simulation is not needed for, so it can be computed beside it
        (:mod:`impact_bringup.job.worker`). A model that refuses q gives
        ``({"error": reason}, None)``."""
        try:
            # over the window: an unstable loop's later, growing contacts count too
            speed = self.base.approach_speed if approach_speed is None else approach_speed
            path = self.path_model(q, h1, h2, activation).simulate(
                approach_speed=speed, window=self.window
            )
            budget = error_budget(self.linear_model(q, h1, h2), speed)
        except ValueError as exc:
            return {"error": str(exc)}, None
        impact = path.impact.as_dict()
        predicted: dict[str, Any] = {
            k: impact[k]
            for k in (
                "peak_penetration",
                "time_of_peak",
                "peak_force",
                "contact_duration",
                "separation_velocity",
                "restitution",
            )
        }
        predicted["saturated_periods"] = path.saturated_periods
        predicted["activation"] = activation or self.base.activation
        predicted["frozen_peak_penetration"] = budget.linear
        return predicted, budget

    def safe_speed(
        self, q: np.ndarray, h1: float, h2: float, force_limit: float
    ) -> tuple[SafeSpeed, float]:
        """The fastest approach at q whose predicted peak force stays at most ``force_limit``
        [N] (:func:`impact_dynamics.linear.safe_speed.max_approach_speed`) and ISO/TS 15066's
        effective-mass speed there (a fixed wall) [m/s].

        Raises:
            ValueError: the model refuses q or the limit.
        """
        speed = max_approach_speed(
            self.path_model(q, h1, h2), force_limit, self.base.approach_speed
        )
        indices, _ = self.indices(q, h1)
        mass_speed = effective_mass_speed(
            indices["effective_mass"], self.base.wall_stiffness, force_limit
        )
        return speed, mass_speed

    def stability_limit(self, q: np.ndarray, h2: float = 1.0) -> StabilityLimit:
        """The h1 limit of the sampled loop at q (h2, K_D, the wall, the control period)."""
        return stable_h1_limit(self.linear_model(q, 1.0, h2))

    def beyond_limit(self, q: np.ndarray, h1: float, h2: float) -> str | None:
        """Why h1 cannot be run at q: beyond the stability limit of the sampled loop there
        (the held loop's spectral radius in contact ≥ 1); None when it is inside."""
        try:
            limit = self.stability_limit(q, h2).h1_limit
        except ValueError:  # a singular configuration: no limit to state (why_not decides)
            return None
        if h1 < limit:
            return None
        period = f"{self.base.control_period * 1e3:g} ms"
        if limit <= 1e-3:  # unstable for any h1: the null damping alone
            return (
                f"the sampled {period} loop is unstable here at h2 = {h2:g} for every h1 "
                "(the null damping alone is beyond its limit)"
            )
        return (
            f"h1 = {h1:g} is beyond the stability limit {limit:.4g} of the sampled {period} "
            "loop at this configuration"
        )


def with_causes(
    prediction: tuple[dict[str, Any], ErrorBudget | None], simulated_peak: float
) -> tuple[dict[str, Any], dict[str, float]]:
    """A :meth:`ImpactPredictor.path_prediction` and the 1-D model's error split into causes,
    each relative to ``simulated_peak`` [m] (``total``: one_d / simulated − 1; empty when the
    model refused the configuration)."""
    predicted, budget = prediction
    if budget is None:
        return predicted, {}
    causes = budget.causes(simulated_peak)
    causes["total"] = budget.one_d / simulated_peak - 1.0
    return predicted, causes
