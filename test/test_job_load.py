"""Issue 22: the main job on a loaded machine, twice at once, with no ROS_DOMAIN_ID set.

Two reduced jobs (``--experiments fig4 --fig4-h1 5``, the code path of ``make run``) start
together beside a process that keeps one core busy. Each must take a private domain of its
own, complete, and print the impact rows of the quiet run committed in ``docs/results.md``,
to the last digit (the impact table and the 1-D error budget). Nothing is timed.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results.md"
ROW = re.compile(r"^fig4_h1_5 .*$", re.M)


def test_two_jobs_beside_a_busy_core_print_the_quiet_rows(tmp_path, job_command) -> None:
    quiet = ROW.findall(RESULTS.read_text())
    assert len(quiet) == 2, quiet  # the impact row and its error-budget row
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        jobs = [
            subprocess.Popen(
                job_command(tmp_path / f"job{i}", "--experiments", "fig4", "--fig4-h1", "5"),
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                env=env,
            )
            for i in range(2)
        ]
        outputs = [job.communicate(timeout=600)[0] for job in jobs]
    finally:
        busy.kill()
        busy.wait()
        for job in jobs:
            if job.poll() is None:
                job.kill()
    domains = []
    for job, out in zip(jobs, outputs, strict=True):
        assert job.returncode == 0, out
        (domain,) = re.findall(r"^ROS domain (\d+) \(private, free", out, re.M)
        domains.append(domain)
        assert ROW.findall(out) == quiet, out
    assert domains[0] != domains[1], domains
