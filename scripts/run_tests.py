"""The suite's test command (`make test`): the tests in two phases, one closing line for both.

1. Every test not marked ``serial`` on pytest-xdist workers, one per core and one more
   (``IMPACT_TEST_WORKERS`` to choose): the tests wait for discovery, child processes and
   service answers about as much as they compute, so a third worker on 2 cores keeps both
   busy (the phase took 137 s on 2 workers, 112 s on 3; 4 gave nothing more);
   ``--dist loadscope``: the tests of one module stay on one worker, so a module fixture (the
   main job's run, a lockstep rig, a Dask cluster) runs once; ``--no-loadscope-reorder``: the
   modules start in collection order, which the root ``conftest.py`` begins with the longest
   (``LONGEST_FIRST``). Each worker has DDS domains of its own (the root ``conftest.py``).
2. The ``serial`` tests (wall-clock timing: realtime rates, timeouts, a loaded machine of
   their own) alone, after the parallel phase, so nothing else runs beside them.

With arguments (``make test PYTEST_ARGS="test/test_x.py -k y"``), pytest runs them as given, in
one process. Exit status: non-zero when a phase failed (a phase that selects no test is fine).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time

COUNT = re.compile(r"(\d+) (passed|failed|skipped|errors?|xfailed|xpassed)\b")
NO_TESTS_COLLECTED = 5
#: Each phase's report: quiet, and its ten slowest tests (where the suite's time goes).
REPORT = ["-q", "--durations=10"]


def _workers() -> int:
    wanted = os.environ.get("IMPACT_TEST_WORKERS")
    return max(1, int(wanted) if wanted else (os.cpu_count() or 1) + 1)


def _phase(args: list[str]) -> tuple[int, dict[str, int]]:
    """Run pytest with ``args``, its output passed through; its exit code and its counts."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "pytest", *args], stdout=subprocess.PIPE, text=True, bufsize=1
    )
    last = ""
    assert proc.stdout is not None
    for line in proc.stdout:
        sys.stdout.write(line)
        sys.stdout.flush()
        if COUNT.search(line):
            last = line
    code = proc.wait()
    counts: dict[str, int] = {}
    for number, word in COUNT.findall(last):
        word = "errors" if word.startswith("error") else word
        counts[word] = counts.get(word, 0) + int(number)
    return (0 if code == NO_TESTS_COLLECTED else code), counts


def main(argv: list[str]) -> int:
    if argv:
        return subprocess.call([sys.executable, "-m", "pytest", *argv])
    start = time.monotonic()
    workers = _workers()
    parallel = (
        ["-n", str(workers), "--dist", "loadscope", "--no-loadscope-reorder"] if workers > 1 else []
    )
    phases = [
        (f"parallel phase ({workers} workers)", [*parallel, *REPORT, "-m", "not serial"]),
        ("serial phase", [*REPORT, "-m", "serial"]),
    ]
    status, total = 0, {}
    for title, args in phases:
        print(f"=== {title}: pytest {' '.join(args)}", flush=True)
        code, counts = _phase(args)
        status = status or code
        for word, number in counts.items():
            total[word] = total.get(word, 0) + number
    failed = total.get("failed", 0) + total.get("errors", 0)
    line = f"{total.get('passed', 0)} passed, {failed} failed"
    if total.get("skipped"):
        line += f", {total['skipped']} skipped"
    print(f"=== both phases in {time.monotonic() - start:.0f} s ===")
    print(f"total: {line}")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
