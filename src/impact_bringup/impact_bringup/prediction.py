"""What the main job predicts for an impact before it runs, for any arm: the indices and the
paper's 1-D model (eq. 35), the sampled linear model (linearised at every period along its
path, the controller's torque saturation included) with the 1-D model's error split into
causes, and the stability limit of the sampled loop (which decides whether an h1 is run).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from impact_bringup.job_config import JobConfig
from impact_dynamics import ArmModel, ImpactConditions, predict_impact
from impact_dynamics.linear.error_budget import ErrorBudget, error_budget
from impact_dynamics.linear.path_impact import PathImpactModel
from impact_dynamics.linear.sampled_impact import SampledImpactModel
from impact_dynamics.linear.sampled_stability import StabilityLimit, stable_h1_limit
from impact_dynamics.measures.indices import configuration_indices


class ImpactPredictor:
    """The predictions of one job (its arm, wall normal n and :class:`JobConfig`).

    Args:
        arm: the job's arm; normal: the wall's outward unit normal (task axes); config: the job.
    """

    def __init__(self, arm: ArmModel, normal: np.ndarray, config: JobConfig) -> None:
        self.arm = arm
        self.normal = normal
        self.config = config

    def indices(self, q: np.ndarray, h1: float) -> tuple[dict[str, float], dict[str, float]]:
        """Indices at q along u = −n and eq. 35's prediction (Pinocchio H and J)."""
        k = self.arm.kinematics(q)
        cfg = self.config
        conditions = ImpactConditions(h1, cfg.wall_stiffness, cfg.approach_speed)
        indices = configuration_indices(k.H, k.J, -self.normal, cfg.kd, conditions).as_dict()
        try:
            predicted = self.one_d_prediction(max(indices["a_x"], 0.0), indices["c_x"])
        except ValueError as exc:
            predicted = {"error": str(exc)}
        return indices, predicted

    def one_d_prediction(self, a_x: float, c_x: float) -> dict[str, Any]:
        """Eq. 35's impact at the job's approach speed and wall stiffness, from a_x [1/s] and
        c_x [1/s²]: peak penetration [m], time to peak and separation time [s] (None when the
        tip never leaves), peak force [N] and the regime.

        Raises:
            ValueError: the model refuses a_x or c_x (:func:`impact_dynamics.predict_impact`).
        """
        pred = predict_impact(a_x, c_x, self.config.approach_speed)
        return {
            "peak_penetration": pred.peak_penetration,
            "time_to_peak": pred.time_to_peak,
            "separation_time": pred.separation_time
            if math.isfinite(pred.separation_time)
            else None,
            "peak_force": pred.peak_force(self.config.wall_stiffness),
            "regime": pred.regime,
        }

    def linear_model(self, q: np.ndarray, h1: float, h2: float) -> SampledImpactModel:
        """The sampled linear impact model at q for the job's wall, K_D and control period."""
        return SampledImpactModel.from_arm(self.arm, q, -self.normal, **self._gains(h1, h2))

    def path_model(self, q: np.ndarray, h1: float, h2: float) -> PathImpactModel:
        """The sampled model linearised at every period along its path from q, with the torque
        limits the job gives the controller (the arm's effort limits, see ``impact_bringup.job``).
        """
        return PathImpactModel.create(
            self.arm,
            q,
            -self.normal,
            **self._gains(h1, h2),
            torque_limit=self.arm.effort_limits.tolist(),
        )

    def _gains(self, h1: float, h2: float) -> dict[str, Any]:
        """Both models' law and wall: K_D [N m s/rad], h1, h2, K_e [N/m], the period T [s]."""
        cfg = self.config
        return {
            "kd": cfg.kd,
            "h1": h1,
            "h2": h2,
            "wall_stiffness": cfg.wall_stiffness,
            "period": cfg.control_period,
        }

    def linear_prediction(
        self, q: np.ndarray, h1: float, h2: float, simulated_peak: float
    ) -> tuple[dict[str, Any], dict[str, float]]:
        """The linear model's prediction at q (:meth:`path_prediction`) and the 1-D model's
        error split into causes relative to ``simulated_peak`` (:func:`with_causes`)."""
        return with_causes(self.path_prediction(q, h1, h2), simulated_peak)

    def path_prediction(
        self, q: np.ndarray, h1: float, h2: float
    ) -> tuple[dict[str, Any], ErrorBudget | None]:
        """The linear model's prediction at q (:meth:`path_model`: linearised at every period,
        the held torque saturated as by the controller) and the error budget of the model
        linearised once at q (:class:`~impact_dynamics.linear.error_budget.ErrorBudget`); what
        the impact's simulation is not needed for, so it can be computed beside it
        (:mod:`impact_bringup.prediction_worker`). A model that refuses q gives
        ``({"error": reason}, None)``."""
        try:
            # over the job's window: an unstable loop's later, growing contacts count too
            path = self.path_model(q, h1, h2).simulate(
                approach_speed=self.config.approach_speed, window=self.config.duration
            )
            budget = error_budget(self.linear_model(q, h1, h2), self.config.approach_speed)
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
        predicted["frozen_peak_penetration"] = budget.linear
        return predicted, budget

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
        period = f"{self.config.control_period * 1e3:g} ms"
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
