"""What every benchmark file shares: the row format, the table printer and a call timer."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

COLUMNS = ("figure", "value", "unit", "floor", "floor_value", "target", "met")


def row(figure: str, value: Any, unit: str, floor: str, floor_value: Any, target: Any, met: Any):
    """One benchmark figure beside the floor measured in the same run."""
    return {
        "figure": figure,
        "value": value,
        "unit": unit,
        "floor": floor,
        "floor_value": floor_value,
        "target": target,
        "met": bool(met),
    }


def time_per_call(fn: Callable[[], object], n: int) -> float:
    """Median over 5 batches of ``n`` calls of the time per call [s] (wall clock)."""
    batches = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        batches.append((time.perf_counter() - start) / n)
    return float(np.median(batches))


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)


def table(rows: list[dict], columns: tuple[str, ...] = COLUMNS) -> str:
    """Rows as an aligned text table."""
    widths = [max([len(c), *(len(_fmt(r.get(c))) for r in rows)]) for c in columns]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    for r in rows:
        lines.append(
            "  ".join(_fmt(r.get(c)).ljust(w) for c, w in zip(columns, widths, strict=True))
        )
    return "\n".join(lines)


def cli(run, argv: list[str] | None = None) -> int:
    """Standalone entry of a bench file: ``python bench/bench_<area>.py [--quick]``."""
    import sys

    argv = sys.argv[1:] if argv is None else argv
    print(table(run(quick="--quick" in argv)))
    return 0
