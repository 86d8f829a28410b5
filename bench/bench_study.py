"""Benchmark of the study (issue 26): a table study for the Panda, default engine vs one worker.

    python bench/bench_study.py [--quick]      (inside scripts/env.sh)

Rows (both measured in this run, one after the other, each from a fresh results folder):

- the throughput [cases/s] of the 20 × 20 study of the Panda's table (the default surface of
  ``python -m impact_bringup.study``: a 0.4 × 0.4 m rectangle on z = 0.2 m, normal +z; both
  planner criteria, three simulated impacts per point) with the default engine (a local Dask
  cluster of one worker process per core) beside the same study on a local cluster of one
  worker; end to end, cluster start-up included, as a user sees it;
- the speed-up of the two, with the number of rows that differ between the two tables in the
  label (0: the engine changes nothing but the time) and the machine's 1-minute load average
  before and after (the machine is shared: other processes take cores from either run).

``--quick``: a 6 × 6 grid. The tables stay in ``bench-results/study-<workers>w/`` (the docs'
heat maps are drawn from the default engine's: ``python -m impact_bringup.study --out
bench-results/study-2w --docs docs/study`` reruns nothing).
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from pathlib import Path

from bench_common import cli, row

OUT = Path(__file__).resolve().parents[1] / "bench-results"
TARGET = 1.8


def _study(grid: int, workers: int) -> tuple[float, list[dict[str, str]], int]:
    """(wall time [s], rows, cases) of a fresh grid × grid Panda table study."""
    from impact_bringup.study.case import StudySpec
    from impact_bringup.study.cli import run_study
    from impact_bringup.study.surface import plane_grid

    points = plane_grid((0.5, 0.0, 0.2), (0.0, 0.0, 1.0), (0.4, 0.4), (grid, grid))
    out = OUT / f"study-{workers}w"
    shutil.rmtree(out, ignore_errors=True)
    start = time.perf_counter()
    store, result = run_study(StudySpec(robot="panda"), points, out, workers=workers)
    seconds = time.perf_counter() - start
    if result.failed:
        raise RuntimeError(f"{len(result.failed)} cases failed: {result.failed}")
    return seconds, store.rows(), len(points)


def run(quick: bool = False) -> list[dict]:
    """The study rows (see the module)."""
    grid = 6 if quick else 20
    default = os.cpu_count() or 1
    load = os.getloadavg()[0]
    t_one, rows_one, cases = _study(grid, 1)
    t_all, rows_all, _ = _study(grid, default)
    load = f"load {load:.1f} -> {os.getloadavg()[0]:.1f}"
    differ = sum(a != b for a, b in zip(rows_one, rows_all, strict=True))
    one, many = cases / t_one, cases / t_all
    return [
        row(
            f"Panda {grid}x{grid} table study throughput, default engine ({default} workers)",
            many,
            "cases/s",
            "the same study on one worker",
            one,
            f">= {TARGET}x one worker",
            many >= TARGET * one,
        ),
        row(
            f"study speed-up, default engine vs one worker ({differ} of {cases} rows differ, "
            f"{load})",
            many / one,
            "x",
            "wall time on one worker [s]",
            t_one,
            f">= {TARGET}x",
            many / one >= TARGET and differ == 0,
        ),
    ]


if __name__ == "__main__":
    sys.exit(cli(run))
