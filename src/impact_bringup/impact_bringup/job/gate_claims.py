"""The claim about the controller's other gate (the ``other_gate`` experiment): the planner's
prediction for the gate it planned for, against the simulated impacts run with that gate."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from impact_bringup.job.impact_run import ImpactRun
from impact_bringup.job.verdict import LINEAR_TOLERANCE, claim


def gate_claims(predicted: Sequence[ImpactRun]) -> list[dict[str, Any]]:
    """The other gate's claim among the impacts with a linear prediction (none without an
    ``other_gate`` impact)."""
    gated = [r for r in predicted if r.experiment == "other_gate"]
    if not gated:
        return []

    def error(run: ImpactRun) -> float:
        return run.predicted_linear["peak_penetration"] / run.metrics.peak_penetration - 1.0

    gate = gated[0].extra.get("activation", "")
    errors = np.array([error(r) for r in gated])
    peaks = ", ".join(
        f"{r.name} {r.metrics.peak_penetration * 1e3:.5f} mm ({error(r) * 100:+.3f} %)"
        for r in gated
    )
    return [
        claim(
            f"With the controller's `{gate}` gate (its detection delay: the first period in "
            "the wall undamped; gravity compensated throughout) the planner's prediction for "
            f"that gate holds within {LINEAR_TOLERANCE * 100:g} % of the simulated peak "
            "(this suite)",
            bool(np.all(np.abs(errors) < LINEAR_TOLERANCE)),
            f"simulated (prediction/simulation − 1): {peaks}",
            activation=gate,
            worst_error=float(errors[int(np.argmax(np.abs(errors)))]),
        )
    ]
