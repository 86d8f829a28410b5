"""PNG figures reproducing the paper's Figures 4–8 from this run's impacts (matplotlib, Agg)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from impact_bringup.experiments import ImpactRun

MM = 1e3


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _predicted(runs: Sequence[ImpactRun]) -> list[float]:
    return [r.predicted.get("peak_penetration", float("nan")) * MM for r in runs]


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
    ax.set_title("Fig. 4: tip motion for several h1, θ = (60°, −60°, −60°)")
    ax.legend()
    return _save(fig, path)


def _gain_plot(runs: Sequence[ImpactRun], gain: str, path: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    xs = [getattr(r, gain) for r in runs]
    ax.plot(xs, [r.metrics.peak_penetration * MM for r in runs], "o-", label="simulated")
    ax.plot(xs, _predicted(runs), "x--", label="1-D model (eq. 35)")
    positive = [x for x in xs if x > 0]
    if positive and max(positive) / min(positive) > 50:
        ax.set_xscale("symlog", linthresh=min(positive))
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
    """Peak penetration vs a configuration index over the self-motion, per elbow branch."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for branch, marker in ((1, "o"), (-1, "s")):
        sel = sorted(
            (r for r in runs if r.extra.get("branch") == branch), key=lambda r: r.indices[index]
        )
        if not sel:
            continue
        xs = [r.indices[index] for r in sel]
        label = "θ2 > 0" if branch > 0 else "θ2 < 0"
        ax.plot(
            xs, [r.metrics.peak_penetration * MM for r in sel], marker, label=f"simulated, {label}"
        )
        ax.plot(xs, _predicted(sel), marker, mfc="none", label=f"1-D model, {label}")
    ax.set_xlabel({"a_x": "a_x [1/s]", "k_x_over_m_x": "k_x / m_x [1/s]"}.get(index, index))
    ax.set_ylabel("peak penetration [mm]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _save(fig, path)


def write_figures(results: dict[str, list[ImpactRun]], out: Path) -> list[Path]:
    """Every figure this run has data for; returns the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if results.get("fig4"):
        written.append(figure4(results["fig4"], out / "fig4_tip_motion_vs_h1.png"))
    if results.get("fig5"):
        written.append(figure5(results["fig5"], out / "fig5_penetration_vs_h2.png"))
    if results.get("fig6"):
        written.append(figure6(results["fig6"], out / "fig6_penetration_vs_h1.png"))
    if results.get("fig78"):
        written.append(
            figure_index(
                results["fig78"],
                "k_x_over_m_x",
                out / "fig7_penetration_vs_kx_over_mx.png",
                "Fig. 7: peak penetration vs k_x/m_x over the self-motion",
            )
        )
        written.append(
            figure_index(
                results["fig78"],
                "a_x",
                out / "fig8_penetration_vs_ax.png",
                "Fig. 8: peak penetration vs a_x over the self-motion",
            )
        )
    return written
