"""PNG figures reproducing the paper's Figures 4–8 from this run's impacts (matplotlib, Agg)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from impact_bringup.job.impact_run import ImpactRun

if TYPE_CHECKING:
    from impact_dynamics import ArmModel

MM = 1e3


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _predicted(runs: Sequence[ImpactRun]) -> list[float]:
    return [r.predicted.get("peak_penetration", float("nan")) * MM for r in runs]


def _linear(runs: Sequence[ImpactRun]) -> list[float]:
    return [r.predicted_linear.get("peak_penetration", float("nan")) * MM for r in runs]


def figure4(runs: Sequence[ImpactRun], path: Path) -> Path:
    """Penetration (tip position into the wall) vs time for several h1."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for run in runs:
        ax.plot(
            [t * MM for t in run.trace_t],
            [x * MM for x in run.trace_penetration],
            label=f"h1 = {run.h1:g}",
        )
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("time after first contact [ms]")
    ax.set_ylabel("tip position into the wall [mm]")
    q = runs[0].q if runs else []
    ax.set_title(
        "Fig. 4: tip motion for several h1, θ = ("
        + ", ".join(f"{math.degrees(v):.0f}°" for v in q)
        + ")"
    )
    ax.legend()
    return _save(fig, path)


def _gain_plot(runs: Sequence[ImpactRun], gain: str, path: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    xs = [getattr(r, gain) for r in runs]
    ax.plot(xs, [r.metrics.peak_penetration * MM for r in runs], "o-", label="simulated")
    ax.plot(xs, _predicted(runs), "x--", label="1-D model (eq. 35)")
    ax.plot(xs, _linear(runs), "+:", ms=10, label="sampled linear model")
    limits = {r.extra["h1_limit"] for r in runs if "h1_limit" in r.extra}
    right = None
    if gain == "h1" and limits:
        limit = limits.pop()
        right = 1.4 * limit
        ax.axvline(limit, color="r", lw=0.8, ls="--")
        ax.annotate(
            f"stability limit h1 = {limit:.1f}",
            (limit, ax.get_ylim()[1]),
            ha="right",
            va="top",
            rotation=90,
            color="r",
            fontsize=8,
        )
    positive = [x for x in xs if x > 0]
    if positive and max(positive) / min(positive) > 50:
        ax.set_xscale("symlog", linthresh=min(positive))
        ax.set_xlim(left=0.0)
    if right is not None:
        ax.set_xlim(right=right)
    ax.set_xlabel(gain)
    ax.set_ylabel("peak penetration [mm]")
    ax.set_title(title)
    ax.legend()
    return _save(fig, path)


def figure5(runs: Sequence[ImpactRun], path: Path) -> Path:
    """Peak penetration vs h2."""
    h1 = runs[0].h1 if runs else float("nan")
    return _gain_plot(runs, "h2", path, f"Fig. 5: peak penetration vs h2 (h1 = {h1:g})")


def figure6(runs: Sequence[ImpactRun], path: Path) -> Path:
    """Peak penetration vs h1."""
    h2 = runs[0].h2 if runs else float("nan")
    return _gain_plot(runs, "h1", path, f"Fig. 6: peak penetration vs h1 (h2 = {h2:g})")


def figure_index(runs: Sequence[ImpactRun], index: str, path: Path, title: str) -> Path:
    """Peak penetration vs a configuration index over the self-motion, per branch (the elbow
    branches of a traced self-motion; one for a searched one)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    labels = {1: "θ2 > 0", -1: "θ2 < 0", 0: "self-motion samples"}
    for branch, marker in ((1, "o"), (-1, "s"), (0, "o")):
        sel = sorted(
            (r for r in runs if r.extra.get("branch") == branch), key=lambda r: r.indices[index]
        )
        if not sel:
            continue
        xs = [r.indices[index] for r in sel]
        label = labels[branch]
        ax.plot(
            xs, [r.metrics.peak_penetration * MM for r in sel], marker, label=f"simulated, {label}"
        )
        ax.plot(xs, _predicted(sel), marker, mfc="none", label=f"1-D model, {label}")
        ax.plot(xs, _linear(sel), "+", ms=9, label=f"linear model, {label}")
    ax.set_xlabel({"a_x": "a_x [1/s]", "k_x_over_m_x": "k_x / m_x [1/s]"}.get(index, index))
    ax.set_ylabel("peak penetration [mm]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _save(fig, path)


def figure_budget(results: dict[str, list[ImpactRun]], path: Path) -> Path:
    """The 1-D model's error split into causes: along Fig. 6 (h1) and along the self-motion."""
    labels = {
        "hold": "hold (1 ms)",
        "null_motion": "null motion (h2)",
        "sliding": "sliding",
        "nonlinear": "rest (nonlinear)",
    }
    panels = [
        ("fig6", "h1", lambda r: r.h1, "Fig. 6 impacts (h2 = 1)"),
        ("fig78", "sweep point", None, "self-motion, its first branch (h1 = h2 = 1)"),
    ]
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.0))
    for ax, (experiment, xlabel, xof, title) in zip(axes, panels, strict=True):
        runs = [r for r in results.get(experiment, []) if r.error_budget]
        if experiment == "fig78" and runs:
            runs = [r for r in runs if r.extra.get("branch") == runs[0].extra.get("branch")]
        if not runs:
            ax.set_visible(False)
            continue
        runs = sorted(runs, key=xof) if xof else runs
        xs = [xof(r) for r in runs] if xof else list(range(len(runs)))
        for cause, label in labels.items():
            ax.plot(xs, [r.error_budget[cause] * 100 for r in runs], ".-", label=label)
        ax.plot(xs, [r.error_budget["total"] * 100 for r in runs], "ko--", label="1-D error")
        ax.axhline(0.0, color="k", lw=0.6)
        if xof:
            ax.set_xscale("symlog", linthresh=0.25)
            ax.set_xlim(left=0.0)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("change of predicted peak [% of simulated]")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=7)
    fig.suptitle("Why eq. 35 misses: its error split into causes", fontsize=11)
    return _save(fig, path)


#: The experiments that have figures of their own, in the order the figures are listed.
FIGURE_EXPERIMENTS = ("fig4", "fig5", "fig6", "fig78")


def experiment_figures(name: str, runs: Sequence[ImpactRun], out: Path) -> list[Path]:
    """The PNG figures of one experiment's runs (none for an experiment without figures, or
    without runs); returns the paths written."""
    if not runs or name not in FIGURE_EXPERIMENTS:
        return []
    out.mkdir(parents=True, exist_ok=True)
    if name == "fig4":
        return [figure4(runs, out / "fig4_tip_motion_vs_h1.png")]
    if name == "fig5":
        return [figure5(runs, out / "fig5_penetration_vs_h2.png")]
    if name == "fig6":
        return [figure6(runs, out / "fig6_penetration_vs_h1.png")]
    return [
        figure_index(
            runs,
            "k_x_over_m_x",
            out / "fig7_penetration_vs_kx_over_mx.png",
            "Fig. 7: peak penetration vs k_x/m_x over the self-motion",
        ),
        figure_index(
            runs,
            "a_x",
            out / "fig8_penetration_vs_ax.png",
            "Fig. 8: peak penetration vs a_x over the self-motion",
        ),
    ]


def render_experiment(
    arm: ArmModel | None,
    name: str,
    runs: Sequence[ImpactRun],
    out: Path,
    wall_point: Sequence[float],
    wall_normal: Sequence[float],
) -> list[Path]:
    """Draw the figures of experiment ``name`` from its ``runs`` into ``out`` (Fig. 4 also
    its GIF, for which ``arm`` is the job's arm); the files written."""
    from impact_bringup.job.animation import FIG4_GIF, write_impact_animation

    paths = experiment_figures(name, runs, Path(out))
    if name == "fig4" and runs:
        gif = write_impact_animation(runs, wall_point, wall_normal, Path(out) / FIG4_GIF, arm=arm)
        paths += [gif] if gif is not None else []
    return paths


def budget_figure(results: dict[str, list[ImpactRun]], out: Path) -> list[Path]:
    """The error-budget figure of every run that has a budget (none without one)."""
    if not any(r.error_budget for runs in results.values() for r in runs):
        return []
    out.mkdir(parents=True, exist_ok=True)
    return [figure_budget(results, out / "error_budget_1d.png")]
