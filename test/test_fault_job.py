"""Fault injection on the main job: a node process dies mid-sweep, or the user presses Ctrl-C.

Runs ``python -m impact_bringup.job`` (the code path of ``make run``) with a long fig6 sweep,
SIGKILLs the controller process (a child of the job) after a few impacts, and checks that the job
ends by itself with a non-zero exit and a clear error naming the dead node, that the run folder
is marked incomplete, that its MCAP reads back with exactly the impacts finished before the kill,
and that no process of the suite is left running. A SIGINT mid-sweep ends the job with exit 130
and a readable recording of the impacts finished, the folder marked incomplete. Waits are
bounded; nothing is timed.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

from impact_common.testing import domain_env

CONTROLLER = "lib/impact_control/impact_controller"
SUITE_EXECUTABLES = (
    "lib/impact_sim/simulator",
    CONTROLLER,
    "lib/impact_planner/impact_planner",
)


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _children(parent: int) -> list[int]:
    """Pids whose parent is ``parent`` (the suite's nodes run in sessions of their own)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == parent:
            found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def test_controller_killed_mid_sweep_ends_the_job_cleanly(tmp_path, job_command, read_mcap):
    job = job_command(
        tmp_path, "--experiments", "fig6", "--h1", ",".join(["1"] * 40),
        "--processes", "separate",  # the controller's own process is the one killed
    )  # fmt: skip
    proc = subprocess.Popen(
        job, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=domain_env(13)
    )
    seen: list[str] = []
    suite_pids: list[int] = []
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            seen.append(line)
            if "[  3/" in line:
                break
        assert any("[  3/" in line for line in seen), "".join(seen)
        children = {pid: _cmdline(pid) for pid in _children(proc.pid)}
        suite_pids = [p for p, cmd in children.items() if any(e in cmd for e in SUITE_EXECUTABLES)]
        (controller,) = [p for p, cmd in children.items() if CONTROLLER in cmd]
        os.kill(controller, signal.SIGKILL)
        out, _ = proc.communicate(timeout=120)  # bounded: a hang fails here
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    text = "".join(seen) + out
    assert proc.returncode not in (0, None, 130), text
    assert proc.returncode > 0, text  # exited by itself, not killed by a signal
    assert "impact_controller" in out and "INCOMPLETE" in out, text
    assert "Traceback" not in text, text

    (run_dir,) = list(tmp_path.iterdir())
    assert (run_dir / "INCOMPLETE").exists()
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is False
    # the cause is named: the controller, killed; the nodes still running are not blamed
    assert "impact_controller (killed by signal 9)" in summary["error"], summary["error"]
    # named by the job's one liveness check, as a NodeDiedError (not a timeout's SuiteError)
    assert summary["error"].startswith("NodeDiedError: node(s) died: "), summary["error"]
    assert "impact_sim (" not in summary["error"], summary["error"]
    done = summary["experiments"].get("fig6", [])
    assert 3 <= len(done) < 40
    messages, metadata = read_mcap(run_dir / "recording.mcap")
    assert sorted(metadata) == sorted(f"impact/{r['name']}" for r in done)
    # (/robot_description is written once per recording, not per impact)
    for topic in ({t for t, _lt, _m in messages} | set(done[0]["messages"])) - {
        "/robot_description"
    }:
        assert sum(1 for t, _lt, _m in messages if t == topic) == sum(
            r["messages"][topic] for r in done
        ), topic
    # every impact recorded in full: no window cut short by the kill
    for run in done:
        meta = metadata[f"impact/{run['name']}"]
        start, end = int(meta["start_ns"]), int(meta["end_ns"])
        assert run["messages"]["/joint_states"] == round((end - start) / 1e6) + 1

    assert len(suite_pids) == 3, children
    left = [p for p in suite_pids if _alive(p)]
    assert not left, {p: _cmdline(p) for p in left}


def test_ctrl_c_mid_sweep_keeps_a_readable_recording(tmp_path, job_command, read_mcap):
    proc = subprocess.Popen(
        job_command(tmp_path, "--experiments", "fig6", "--h1", ",".join(["1"] * 40)),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=domain_env(12),
        # a Ctrl-C reaches the job even when this test runs in a background shell job, whose
        # children inherit SIGINT ignored (Python then installs no KeyboardInterrupt handler)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    seen = []
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        seen.append(line)
        if "[  3/" in line:
            break
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, "".join(seen) + out
    (run_dir,) = list(tmp_path.iterdir())
    assert (run_dir / "INCOMPLETE").exists()
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is False and "interrupted" in summary["error"]
    done = summary["experiments"]["fig6"]
    assert len(done) >= 3
    messages, metadata = read_mcap(run_dir / "recording.mcap")
    assert len(metadata) == len(done)
    assert sum(1 for topic, _t, _m in messages if topic == "/joint_states") == sum(
        r["messages"]["/joint_states"] for r in done
    )
