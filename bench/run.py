"""The benchmark suite: every figure beside the floor measured in the same run.

    make bench            (or: scripts/in-env python bench/run.py [--quick] [--only sim,control])

Each ``bench/bench_<area>.py`` has ``run(quick: bool) -> list[dict]`` returning rows with keys
figure, value, unit, floor, floor_value, target, met. This script runs them one after the other
(never in parallel: they measure time), prints one table and writes
``bench-results/<UTC time>.json`` with the machine's description. Not part of the test suite.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the bench files import bench_common

from bench_common import table  # noqa: E402

AREAS = ("control", "sim", "planner", "system", "arms", "study")


def _load(area: str):
    path = HERE / f"bench_{area}.py"
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location(f"bench_{area}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def machine() -> dict[str, str]:
    """What the numbers were measured on."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "cpu": cpu,
        "cores": str(os.cpu_count()),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks; exit 0 even when a target is missed (the table says so)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--only", default=",".join(AREAS), help="comma-separated areas")
    parser.add_argument("--output", type=Path, default=Path("bench-results"))
    args = parser.parse_args(argv)
    rows: list[dict] = []
    for area in [a for a in args.only.split(",") if a]:
        module = _load(area)
        if module is None:
            print(f"(no bench/bench_{area}.py)")
            continue
        started = time.monotonic()
        print(f"== {area} ...", flush=True)
        for row in module.run(quick=args.quick):
            rows.append({"area": area, **row})
        print(f"   {time.monotonic() - started:.1f} s", flush=True)
    print()
    print(table(rows, ("area", "figure", "value", "unit", "floor", "floor_value", "target", "met")))
    args.output.mkdir(parents=True, exist_ok=True)
    info = machine()
    out = args.output / f"{info['date'].replace(':', '')}.json"
    out.write_text(json.dumps({"machine": info, "rows": rows}, indent=2, default=str))
    print(f"\n{sum(bool(r.get('met')) for r in rows)}/{len(rows)} targets met; wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
