"""A finished study's heat maps and summary, from its table alone (matplotlib, Agg).

Heat maps over the surface (grid coordinates u, v [m] along e₁, e₂; a CSV study's points as a
scatter over x, y): the simulated peak penetration of the best plan [mm], its gain over the
nominal configuration 1 − peak / nominal peak [%] and the planned a_x [1/s] (eq. 35). Skipped
points are blank. The summary (``summary.json``, ``summary.md``) counts the cases by status and
reason and gives the spread of the gain, the predicted-vs-simulated error of each plan and the
best and worst points.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

MM = 1e3


def _float(row: dict[str, str], key: str) -> float:
    text = row.get(key, "")
    return float(text) if text not in ("", None) else math.nan


def best_plan(criteria: Sequence[str]) -> str:
    """The criterion whose plan the maps show: least penetration when it was planned."""
    return "peak_penetration" if "peak_penetration" in criteria else criteria[0]


def _grid(rows: Sequence[dict[str, str]], key: str, scale: float) -> tuple[np.ndarray, ...]:
    """(u, v, values) as 2-D arrays over the grid indices (NaN where missing)."""
    ni = 1 + max(int(r["i"]) for r in rows)
    nj = 1 + max(int(r["j"]) for r in rows)
    u, v, z = (np.full((nj, ni), math.nan) for _ in range(3))
    for r in rows:
        i, j = int(r["i"]), int(r["j"])
        u[j, i], v[j, i], z[j, i] = _float(r, "u"), _float(r, "v"), scale * _float(r, key)
    return u, v, z


def heat_map(
    rows: Sequence[dict[str, str]], key: str, scale: float, label: str, title: str, path: Path
) -> Path:
    """One map of column ``key`` × ``scale`` over the surface, saved as a PNG at ``path``."""
    fig, ax = plt.subplots(figsize=(5.6, 4.6))
    gridded = rows and all(r.get("u") not in ("", None) for r in rows)
    if gridded:
        u, v, z = _grid(rows, key, scale)
        mesh = ax.pcolormesh(u, v, np.ma.masked_invalid(z), shading="nearest", cmap="viridis")
        ax.set_xlabel("u along e1 [m]")
        ax.set_ylabel("v along e2 [m]")
        ax.set_aspect("equal")
    else:
        x = [_float(r, "x") for r in rows]
        y = [_float(r, "y") for r in rows]
        z = [scale * _float(r, key) for r in rows]
        mesh = ax.scatter(x, y, c=z, cmap="viridis", s=30)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    fig.colorbar(mesh, ax=ax, label=label)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_maps(
    rows: Sequence[dict[str, str]], criteria: Sequence[str], out: Path, name: str
) -> list[Path]:
    """The heat maps of a study into ``out`` (file names start with ``name``): the peak, its
    gain and a_x; with a force limit also the permitted speed and its gain (the fastest plan)."""
    out.mkdir(parents=True, exist_ok=True)
    best = best_plan(criteria)
    a_x = "a_x" if "a_x" in criteria else best
    fast = "max_approach_speed" if "max_approach_speed" in criteria else best
    speeds = []
    if any(math.isfinite(_float(r, f"plan_{fast}_max_speed")) for r in rows):
        speeds = [
            heat_map(rows, f"plan_{fast}_max_speed", 1.0, "permitted approach speed [m/s]",
                     f"{name}: v_max at the {fast} plan", out / f"{name}_max_speed.png"),
            heat_map(rows, f"speed_gain_{fast}", 100.0, "speed gain over nominal [%]",
                     f"{name}: v_max / nominal v_max - 1 ({fast} plan)",
                     out / f"{name}_speed_gain.png"),
        ]  # fmt: skip
    return [
        *speeds,
        heat_map(rows, f"plan_{best}_simulated_peak", MM, "peak penetration [mm]",
                 f"{name}: simulated peak at the {best} plan", out / f"{name}_planned_peak.png"),
        heat_map(rows, f"gain_{best}", 100.0, "gain over nominal [%]",
                 f"{name}: 1 - peak / nominal peak ({best} plan)", out / f"{name}_gain.png"),
        heat_map(rows, f"plan_{a_x}_a_x", 1.0, "a_x [1/s]",
                 f"{name}: a_x of the {a_x} plan (eq. 35)", out / f"{name}_a_x.png"),
    ]  # fmt: skip


def _stats(values: Sequence[float]) -> dict[str, float] | None:
    v = np.asarray([x for x in values if math.isfinite(x)])
    if v.size == 0:
        return None
    return {
        "min": float(v.min()),
        "median": float(np.median(v)),
        "max": float(v.max()),
        "count": int(v.size),
    }


def summary(rows: Sequence[dict[str, str]], criteria: Sequence[str]) -> dict[str, Any]:
    """Counts by status and reason, and the spread of gains and prediction errors."""
    status = Counter(r["status"] for r in rows)
    reasons = Counter(  # "<configuration>: <kind>" without the details
        ": ".join(part.split(": ")[:2]) for r in rows for part in r["reason"].split("; ") if part
    )
    out: dict[str, Any] = {
        "cases": len(rows),
        "status": dict(status),
        "skip_reasons": dict(reasons.most_common(10)),
    }
    best = best_plan(criteria)
    for c in criteria:
        sim = [_float(r, f"plan_{c}_simulated_peak") for r in rows]
        out[f"gain_{c}"] = _stats([_float(r, f"gain_{c}") for r in rows])
        out[f"plan_{c}_simulated_peak_m"] = _stats(sim)
        linear = [_float(r, f"plan_{c}_predicted_linear") for r in rows]
        out[f"plan_{c}_linear_error"] = _stats(
            [p / s - 1.0 for p, s in zip(linear, sim, strict=True)]
        )
        out[f"plan_{c}_saturated_cases"] = sum(
            _float(r, f"plan_{c}_saturated_steps") > 0 for r in rows
        )
        speeds = [_float(r, f"plan_{c}_max_speed") for r in rows]
        if any(math.isfinite(v) for v in speeds):
            out[f"plan_{c}_max_speed_m_s"] = _stats(speeds)
            out[f"speed_gain_{c}"] = _stats([_float(r, f"speed_gain_{c}") for r in rows])
            out[f"plan_{c}_joint_speed_bound_cases"] = sum(
                r.get(f"plan_{c}_max_speed_limited_by") == "joint_speed" for r in rows
            )
    nominal_speeds = [_float(r, "nominal_max_speed") for r in rows]
    if any(math.isfinite(v) for v in nominal_speeds):
        out["nominal_max_speed_m_s"] = _stats(nominal_speeds)
        out["nominal_max_speed_effective_mass_m_s"] = _stats(
            [_float(r, "nominal_max_speed_effective_mass") for r in rows]
        )
    out["nominal_simulated_peak_m"] = _stats([_float(r, "nominal_simulated_peak") for r in rows])
    ranked = sorted(
        (r for r in rows if math.isfinite(_float(r, f"gain_{best}"))),
        key=lambda r: _float(r, f"gain_{best}"),
    )
    if ranked:

        def point(r: dict[str, str]) -> dict[str, Any]:
            return {"case": r["case"], "point": [_float(r, k) for k in ("x", "y", "z")],
                    "gain": _float(r, f"gain_{best}")}  # fmt: skip

        out["best_point"], out["worst_point"] = point(ranked[-1]), point(ranked[0])
    return out


def write_summary(info: dict[str, Any], out: Path) -> list[Path]:
    """``summary.json`` and a short ``summary.md`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(info, indent=2) + "\n")
    lines = ["# Study summary", ""]
    for key, value in info.items():
        if isinstance(value, dict) and {"min", "median", "max"} <= set(value):
            lines.append(
                f"- {key}: median {value['median']:.4g} (min {value['min']:.4g}, "
                f"max {value['max']:.4g}, {value['count']} cases)"
            )
        else:
            lines.append(f"- {key}: {value}")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    return [out / "summary.json", out / "summary.md"]
