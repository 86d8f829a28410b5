"""The paper's claims, each checked against this run's simulated impacts.

Verdicts: ``held``, ``not held``, ``not checked`` (the run did not include the experiment) and
``not applicable`` (the experiment's impacts were skipped because their configuration cannot
touch this wall; the evidence gives the reason).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from impact_bringup.job.experiments import (
    FIG5,
    FIG6,
    FIG78,
    NEIGHBOUR,
    PAPER_CONFIGURATION,
    PLANNER,
    PLANNER_CRITERIA,
    SWEEP_BEST,
    optimum_name,
)
from impact_bringup.job.gate_claims import gate_claims
from impact_bringup.job.impact_run import ImpactRun, SkippedImpact
from impact_bringup.job.speed_claims import speed_claims
from impact_bringup.job.verdict import LINEAR_TOLERANCE, claim, not_applicable

FIG6_MONOTONIC = "Increasing h1 (net damping) reduces penetration (Sections 3.4, 5.3; Fig. 6)"
FIG6_SUNK = "At high h1 the end-effector stays sunk into the surface (Section 5.3)"
FIG5_SLIGHT = "Increasing h2 increases penetration only slightly (Fig. 5)"
FIG56_RATIO = "h2 changes penetration far less than the same kind of change in h1 (Figs. 5 and 6)"
FIG8_AX = (
    "The configuration with the largest a_x is globally the one with least penetration "
    "(Section 5.4, Fig. 8)"
)
FIG7_KXMX = "The largest k_x/m_x does not quite give the least penetration (Fig. 7)"
#: The baseline configuration's name in the paper's own words (another arm's: its description).
PAPER_BASELINE = "the paper's test configuration"
PLANNER_AX = (
    "Choosing the configuration with the largest a_x reduces the impact force against "
    f"{PAPER_BASELINE} (Section 4)"
)
PLANNER_PEAK = (
    "Choosing the configuration with the least predicted penetration (the sampled linear "
    "model) reduces the impact force (this suite)"
)


def _peaks(runs: Sequence[ImpactRun]) -> np.ndarray:
    return np.array([r.metrics.peak_penetration for r in runs])


def _spread(values: np.ndarray) -> float:
    """(max − min) / min: the relative change over an experiment's range."""
    return float((values.max() - values.min()) / values.min())


#: Values closer than this (relative) are ties for the rank correlation: mirror-image
#: configurations of the sweep have peaks equal to ~1e-12, and their order must not decide it.
TIE_TOLERANCE = 1e-9


def _ranks(values: np.ndarray) -> np.ndarray:
    """Ranks 0..n-1 with ties (within :data:`TIE_TOLERANCE`) given their average rank."""
    values = np.asarray(values, dtype=float)
    order = np.argsort(values, kind="stable")
    ranks = np.empty(len(values))
    start = 0
    while start < len(order):
        end = start + 1
        scale = max(abs(values[order[start]]), 1e-300)
        while end < len(order) and values[order[end]] - values[order[start]] <= (
            TIE_TOLERANCE * scale
        ):
            end += 1
        ranks[order[start:end]] = 0.5 * (start + end - 1)
        start = end
    return ranks


def _rank_correlation(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation, ties at their average rank."""
    return float(np.corrcoef(_ranks(x), _ranks(y))[0, 1])


def evaluate_claims(
    results: dict[str, list[ImpactRun]],
    skipped: Sequence[SkippedImpact] = (),
    baseline: str = PAPER_BASELINE,
) -> list[dict[str, Any]]:
    """Verdicts on the paper's Section 5 claims from the runs of each experiment; claims whose
    impacts were ``skipped`` are "not applicable" with the reason. ``baseline`` names the
    configuration the planner's answers are compared with (the paper's test configuration,
    another arm's nominal one)."""
    out = [
        {**c, "claim": c["claim"].replace(PAPER_BASELINE, baseline),
         "evidence": c["evidence"].replace(PAPER_BASELINE, baseline)}
        for c in _evaluate(results, skipped, baseline)
    ]  # fmt: skip
    return out


def _evaluate(
    results: dict[str, list[ImpactRun]], skipped: Sequence[SkippedImpact], baseline: str
) -> list[dict[str, Any]]:
    """:func:`evaluate_claims` in the paper's words."""
    out = []

    def missing(*experiments: str, names: Sequence[str] = ()) -> list[SkippedImpact]:
        return [
            s for s in skipped if s.experiment in experiments and (not names or s.name in names)
        ]

    fig6 = sorted(results.get(FIG6, []), key=lambda r: r.h1)
    fig5 = sorted(results.get(FIG5, []), key=lambda r: r.h2)
    if len(fig6) < 2 and missing(FIG6):
        out += [not_applicable(t, missing(FIG6)) for t in (FIG6_MONOTONIC, FIG6_SUNK)]
    if len(fig5) < 2 and missing(FIG5):
        out += [not_applicable(t, missing(FIG5)) for t in (FIG5_SLIGHT, FIG56_RATIO)]
    if len(fig6) >= 2:
        peaks = _peaks(fig6)
        decreasing = bool(np.all(np.diff(peaks) < 0))
        out.append(
            claim(
                FIG6_MONOTONIC,
                decreasing,
                f"peak penetration {peaks[0] * 1e3:.4f} mm at h1={fig6[0].h1:g} → "
                f"{peaks[-1] * 1e3:.4f} mm at h1={fig6[-1].h1:g}"
                + ("" if decreasing else " (not monotonic)"),
                h1=[r.h1 for r in fig6],
                peak_penetration_m=peaks.tolist(),
            )
        )
        last = fig6[-1]
        out.append(
            claim(
                FIG6_SUNK,
                not last.metrics.separated,
                f"h1={last.h1:g}: "
                + (
                    "no separation within the recorded window"
                    if not last.metrics.separated
                    else f"separated after {last.metrics.contact_duration * 1e3:.2f} ms"
                ),
                h1=last.h1,
                separated=last.metrics.separated,
            )
        )
    if len(fig5) >= 2:
        peaks5 = _peaks(fig5)
        out.append(
            claim(
                FIG5_SLIGHT,
                bool(peaks5[-1] >= peaks5[0] and _spread(peaks5) < 0.25),
                f"h2 {fig5[0].h2:g} → {fig5[-1].h2:g}: peak {peaks5[0] * 1e3:.4f} → "
                f"{peaks5[-1] * 1e3:.4f} mm ({_spread(peaks5) * 100:.1f} % spread)",
                h2=[r.h2 for r in fig5],
                peak_penetration_m=peaks5.tolist(),
            )
        )
        if len(fig6) >= 2:
            s5, s6 = _spread(peaks5), _spread(_peaks(fig6))
            out.append(
                claim(
                    FIG56_RATIO,
                    bool(s5 < 0.5 * s6),
                    f"relative spread over the h2 range {s5 * 100:.1f} % vs over the h1 range "
                    f"{s6 * 100:.1f} %",
                    spread_h2=s5,
                    spread_h1=s6,
                )
            )
    sweep = results.get(FIG78, [])
    if len(sweep) < 3 and missing(FIG78):
        out += [not_applicable(t, missing(FIG78)) for t in (FIG8_AX, FIG7_KXMX)]
    if len(sweep) >= 3:
        peaks = _peaks(sweep)
        a_x = np.array([r.indices["a_x"] for r in sweep])
        kxmx = np.array([r.indices["k_x_over_m_x"] for r in sweep])
        mass = np.array([r.indices["effective_mass"] for r in sweep])
        best = int(np.argmin(peaks))
        out.append(
            claim(
                FIG8_AX,
                int(np.argmax(a_x)) == best,
                f"least penetration {peaks[best] * 1e3:.4f} mm at {sweep[best].name} "
                f"(a_x={a_x[best]:.2f} 1/s); largest a_x {a_x.max():.2f} 1/s at "
                f"{sweep[int(np.argmax(a_x))].name} "
                f"({peaks[int(np.argmax(a_x))] * 1e3:.4f} mm); rank correlation "
                f"(a_x, penetration) = {_rank_correlation(a_x, peaks):.3f}",
                rank_correlation_a_x=_rank_correlation(a_x, peaks),
                rank_correlation_k_x_over_m_x=_rank_correlation(kxmx, peaks),
                rank_correlation_effective_mass=_rank_correlation(mass, peaks),
            )
        )
        out.append(
            claim(
                FIG7_KXMX,
                int(np.argmax(kxmx)) != best,
                f"largest k_x/m_x at {sweep[int(np.argmax(kxmx))].name} "
                f"({peaks[int(np.argmax(kxmx))] * 1e3:.4f} mm) vs least penetration at "
                f"{sweep[best].name}; rank correlation = {_rank_correlation(kxmx, peaks):.3f}",
            )
        )
    planner = {r.name: r for r in results.get(PLANNER, [])}
    paper = planner.get(PAPER_CONFIGURATION)
    for criterion, text in zip(PLANNER_CRITERIA, (PLANNER_AX, PLANNER_PEAK), strict=True):
        name = optimum_name(criterion)
        gone = missing(PLANNER, names=(name, PAPER_CONFIGURATION))
        if gone and (paper is None or name not in planner):
            out.append(not_applicable(text, gone))
            continue
        best = planner.get(optimum_name(criterion))
        if best is None or paper is None or not paper.metrics.peak_penetration > 0:
            continue
        gain = 1.0 - best.metrics.peak_penetration / paper.metrics.peak_penetration
        out.append(
            claim(
                text,
                bool(gain > 0),
                f"planner's configuration {best.metrics.peak_penetration * 1e3:.4f} mm "
                f"(a_x={best.indices['a_x']:.2f} 1/s, m={best.indices['effective_mass']:.3f} kg) "
                f"vs the paper's test configuration {paper.metrics.peak_penetration * 1e3:.4f} mm "
                f"(a_x={paper.indices['a_x']:.2f} 1/s, m={paper.indices['effective_mass']:.3f} kg):"
                f" {gain * 100:+.1f} % less penetration; peak force "
                f"{best.metrics.peak_force:.1f} N vs {paper.metrics.peak_force:.1f} N",
                reduction=gain,
            )
        )
    every = [r for runs in results.values() for r in runs if "peak_penetration" in r.predicted]
    if every:
        errors = np.array(
            [r.predicted["peak_penetration"] / r.metrics.peak_penetration - 1.0 for r in every]
        )
        out.append(
            claim(
                "The 1-D model ẍ + a_x ẋ + c_x x = 0 (eq. 35) predicts the simulated peak "
                "penetration (within 10 %)",
                bool(np.all(np.abs(errors) < 0.10)),
                f"prediction/simulation − 1 over {len(every)} impacts: median "
                f"{np.median(errors) * 100:+.1f} %, "
                f"worst {errors[np.argmax(np.abs(errors))] * 100:+.1f} %",
                median_error=float(np.median(errors)),
                worst_error=float(errors[np.argmax(np.abs(errors))]),
            )
        )
    out.extend(linear_model_claims(results, baseline))
    return out


#: Joint-speed growth (last 10 ms / first 10 ms of an impact) below which the motion died out,
#: and above which it did not.
STABLE_GROWTH = 0.1
UNSTABLE_GROWTH = 0.5
#: How much more than its sweep's best the planner's least-penetration answer may penetrate.
PLANNER_TOLERANCE = 0.001


def linear_model_claims(
    results: dict[str, list[ImpactRun]], baseline: str = PAPER_BASELINE
) -> list[dict[str, Any]]:
    """This suite's claims about the sampled linear model: its accuracy, the stability limit
    of the sampled loop at the ``baseline`` configuration, and the planner's least-penetration
    answer checked by simulation."""
    out = []
    predicted = [
        r for runs in results.values() for r in runs if "peak_penetration" in r.predicted_linear
    ]
    # every impact, an unstable loop's too (the model follows the whole window); also beside
    beyond = [r for r in predicted if r.h1 > r.extra.get("h1_limit", math.inf)]
    every = predicted
    saturated = [r for r in every if r.extra.get("saturated_steps")]

    def error(run: ImpactRun) -> float:
        return run.predicted_linear["peak_penetration"] / run.metrics.peak_penetration - 1.0

    if every:
        errors = np.array([error(r) for r in every])
        worst = int(np.argmax(np.abs(errors)))
        top = max(map(error, saturated), key=abs, default=0.0)
        beside = [f"{len(saturated)} saturated: worst {top:+.3%}"] if saturated else []
        beside += [f"beyond the stability limit {r.name}: {error(r):+.3%}" for r in beyond]
        out.append(
            claim(
                "The sampled linear model (linearised at every 1 ms period along its path, the "
                "torque held over each period and saturated as by the controller, followed over "
                "the whole recorded window) predicts the "
                f"simulated peak penetration within {LINEAR_TOLERANCE * 100:g} % (this suite)",
                bool(np.all(np.abs(errors) < LINEAR_TOLERANCE)),
                f"prediction/simulation − 1 over {len(every)} impacts: median "
                f"{np.median(errors) * 100:+.3f} %, worst {errors[worst] * 100:+.3f} % at "
                f"{every[worst].name}" + "".join(f"; {b}" for b in beside),
                median_error=float(np.median(errors)),
                worst_error=float(errors[worst]),
                worst_at=every[worst].name,
                saturated=[r.name for r in saturated],
            )
        )
    out.extend(gate_claims(every))
    out.extend(speed_claims(every))
    limited = [r for runs in results.values() for r in runs if "h1_limit" in r.extra]
    limit = limited[0].extra["h1_limit"] if limited else math.nan
    inside = [r for r in limited if r.h1 < limit]
    beyond = [r for r in limited if r.h1 > limit]
    if inside and beyond:
        growth_in = [r.extra.get("joint_speed_growth", math.nan) for r in inside]
        growth_out = [r.extra.get("joint_speed_growth", math.nan) for r in beyond]
        # stable: the motion dies out (joint speeds fall 10× within the window); unstable:
        # it does not (a growing oscillation, bounded only by the torque limits)
        held = bool(
            inside
            and beyond
            and all(g < STABLE_GROWTH for g in growth_in)
            and all(g > UNSTABLE_GROWTH for g in growth_out)
        )
        out.append(
            claim(
                f"The 1 kHz sampled loop is stable up to h1 = {limit:.2f} at {baseline} "
                "(spectral radius of the held loop in contact = 1) and unstable beyond "
                "(this suite)",
                held,
                _radius_evidence(limited)
                + "largest joint speed over the last 10 ms / over the first 10 ms: "
                + ", ".join(
                    f"h1 = {r.h1:g} ({r.h1 / limit:.2f} × limit): "
                    f"{r.extra.get('joint_speed_growth', math.nan):.3g} "
                    f"(torque saturated in {r.extra.get('saturated_steps', 0)} steps)"
                    for r in limited
                ),
                h1_limit=limit,
            )
        )
    planner = {r.name: r for r in results.get(PLANNER, [])}
    answer = planner.get(optimum_name("peak_penetration"))
    rivals = [run for name, run in planner.items() if name.startswith(NEIGHBOUR)]
    best = planner.get(SWEEP_BEST)
    if answer is not None and best is not None:
        x = answer.metrics.peak_penetration
        sweep = results.get(FIG78, [])
        sweep_best = min(sweep, key=lambda r: r.metrics.peak_penetration) if sweep else None
        gap = x / best.metrics.peak_penetration - 1.0
        # no worse than the best sample of its own sweep (a searched sweep is ranked by eq. 35,
        # so the refined answer may be far better than any of its samples)
        held = bool(
            gap < PLANNER_TOLERANCE
            and all(x <= r.metrics.peak_penetration for r in rivals)
            and (sweep_best is None or x <= sweep_best.metrics.peak_penetration)
        )
        out.append(
            claim(
                "The planner's least-penetration configuration (criterion peak_penetration on "
                "the linear model) is confirmed by simulation (this suite)",
                held,
                f"simulated {x * 1e3:.5f} mm; its {len(rivals)} neighbours on the self-motion "
                + ", ".join(f"{r.metrics.peak_penetration * 1e3:.5f}" for r in rivals)
                + f" mm; the best sample of its sweep {best.metrics.peak_penetration * 1e3:.5f}"
                f" mm ({gap * 100:+.3f} %)"
                + (
                    f"; the best of the {len(sweep)} simulated Fig. 7/8 points "
                    f"{sweep_best.metrics.peak_penetration * 1e3:.5f} mm ({sweep_best.name})"
                    if sweep_best
                    else ""
                ),
                gap_to_sweep_best=gap,
            )
        )
    return out


def _radius_evidence(limited: Sequence[ImpactRun]) -> str:
    """The spectral radius of the held loop just below and above the limit (recorded by the
    ``stability`` experiment), as the claim's first evidence."""
    run = next((r for r in limited if "radius_below" in r.extra), None)
    if run is None:
        return ""
    return (
        f"spectral radius {run.extra['radius_below']:.6f} at 0.999 × limit and "
        f"{run.extra['radius_above']:.6f} at 1.001 × limit; "
    )
