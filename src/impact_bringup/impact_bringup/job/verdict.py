"""One claim's verdict as the job reports it (``summary.json``, ``results.md``): the record every
claim module builds, and the linear model's claimed accuracy they judge it by."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from impact_bringup.job.impact_run import SkippedImpact

#: The linear model's claimed accuracy on the simulated peak penetration.
LINEAR_TOLERANCE = 0.005


def claim(text: str, held: bool | None, evidence: str, **numbers: Any) -> dict[str, Any]:
    """One claim's verdict; ``held`` None when this run had no data for it."""
    verdict = "not checked" if held is None else ("held" if held else "not held")
    return {"claim": text, "verdict": verdict, "evidence": evidence, "numbers": numbers}


def not_applicable(text: str, skipped: Sequence[SkippedImpact]) -> dict[str, Any]:
    """The verdict of a claim whose impacts were skipped, with the first reason."""
    first = skipped[0]
    return {
        "claim": text,
        "verdict": "not applicable",
        "evidence": f"not applicable here: {len(skipped)} impact(s) skipped "
        f"({first.name}: {first.reason})",
        "numbers": {"skipped": [s.name for s in skipped]},
    }
