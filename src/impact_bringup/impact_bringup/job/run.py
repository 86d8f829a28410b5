"""The main job's run: start the suite, run the experiments, and collect the :class:`JobOutcome`.

:func:`run_job` starts simulator, controller and planner as separate processes (the simulator in
lockstep, so the results are deterministic and do not depend on machine load), records every
impact of the configured experiments into the run folder (``recording.mcap``, ``csv/``, the
nodes' logs) and returns what happened: the runs, the skipped impacts, the claims evaluated on
them, and whether the run finished. :mod:`impact_bringup.job.report` writes and prints it.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from rclpy.signals import SignalHandlerOptions

from impact_bringup.graph.client import NodeDiedError, SuiteClient, SuiteError
from impact_bringup.graph.discovery_profile import with_discovery_profile
from impact_bringup.graph.recorded import RECORDED_TOPICS
from impact_bringup.graph.suite import PAIRED, SUITE_NODES, Suite, default_env
from impact_bringup.job.claims import evaluate_claims
from impact_bringup.job.config import job_arm
from impact_bringup.job.experiments import (
    ExperimentRunner,
    ImpactRun,
    JobConfig,
    SkippedImpact,
    run_experiments,
)
from impact_bringup.job.recording import McapRecorder
from impact_bringup.job.rendering import FigureRenders
from impact_bringup.job.scene_recording import SCENE_TOPICS
from impact_common.background import Spinner, wait_for
from impact_common.domains import lease_domain
from impact_common.hot_loop import HotLoop
from impact_dynamics.planning.plan_request import PlanningError
from impact_dynamics.planning.planner_choice import impact_planner

#: The file a run folder keeps until its run has finished.
INCOMPLETE = "INCOMPLETE"


@dataclass
class JobOutcome:
    """What one run of the job did.

    Attributes:
        config: the job's parameters.
        run_dir: the run folder.
        results: the runs of each experiment, by experiment name (all runs made, also when the
            job stopped early).
        skipped: the impacts not run, and why.
        seconds: wall time of each experiment [s].
        counts: messages recorded per topic.
        code: exit status: 0 finished, 1 failed, 130 interrupted.
        error: what stopped the run, None when it finished.
        claims: the paper's claims evaluated on ``results`` (empty when nothing ran).
        started: ``time.monotonic()`` at the start of the run.
        renders: the figures being drawn in a worker (:mod:`impact_bringup.job.rendering`;
            the report draws the others, takes these and closes it), None without one.
    """

    config: JobConfig
    run_dir: Path
    results: dict[str, list[ImpactRun]] = field(default_factory=dict)
    skipped: list[SkippedImpact] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    code: int = 1
    error: str | None = None
    claims: list[dict[str, Any]] = field(default_factory=list)
    started: float = field(default_factory=time.monotonic)
    renders: FigureRenders | None = None

    @property
    def complete(self) -> bool:
        """True when every experiment ran to the end."""
        return self.code == 0


def unreachable_wall(config: JobConfig) -> str | None:
    """Why no configuration of the arm can touch the wall at its point, or None if one can.

    The planner's own search (pure, a few ms) over the self-motion of ``wall_point``: a point
    outside the workspace, or one every configuration of which leaves the joint limits or is
    singular, is refused.
    """
    planner = impact_planner(job_arm(config.robot), np.asarray(config.kd))
    try:
        planner.plan(
            np.asarray(config.wall_point, dtype=float),
            np.asarray(config.wall_normal, dtype=float),
            approach_speed=config.approach_speed,
            wall_stiffness=config.wall_stiffness,
        )
    except PlanningError as exc:
        return str(exc)
    return None


def new_run_dir(parent: Path) -> Path:
    """A fresh folder ``parent/<UTC time>[-N]``; never an existing one."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    for i in range(1000):
        path = parent / (stamp if i == 0 else f"{stamp}-{i}")
        try:
            path.mkdir(parents=True, exist_ok=False)
            return path
        except FileExistsError:
            continue
    raise RuntimeError(f"could not create a new run folder under {parent}")


def suite_overrides(config: JobConfig) -> dict[str, dict[str, Any]]:
    """Parameters each node gets for the job: the robot and every arm-sized parameter (the
    installed params files hold the paper arm's values), the simulator in lockstep on the
    configured wall."""
    arm = job_arm(config.robot)
    robot = {"robot": config.robot}
    return {
        "impact_sim": {
            **robot,
            "mode": "lockstep",
            "command_reliability": "reliable",
            "lockstep_timeout": 1.0,
            "initial_position_deg": [math.degrees(v) for v in config.test_q],
            "wall_point": list(config.wall_point),
            "wall_normal": list(config.wall_normal),
            "wall_stiffness": config.wall_stiffness,
            "approach_speed": config.approach_speed,
            "publish_period": config.control_period,
            "gravity": list(config.gravity),
        },
        # The job's gate (``always`` by default: the command a function of the state alone, as
        # in the paper's tests, which start at the wall); gravity compensated, gated or not.
        "impact_controller": {
            **robot,
            "use_sim_time": True,
            "kd": list(config.kd),
            "torque_limit": arm.effort_limits.tolist(),
            "default_normal": list(config.wall_normal),
            "activation": config.activation,
            "gravity": list(config.gravity),
            "wall_stiffness": config.wall_stiffness,
            "control_period": config.control_period,
        },
        "impact_planner": {
            **robot,
            "gravity": list(config.gravity),
            "torque_limit": arm.effort_limits.tolist(),
            "kd": list(config.kd),
            "wall_stiffness": config.wall_stiffness,
            "control_period": config.control_period,
        },
    }


class Progress:
    """One line per impact: how many are done and an estimate of the time left."""

    def __init__(self) -> None:
        self.started = time.monotonic()

    def __call__(self, done: int, total: int, name: str) -> None:
        elapsed = time.monotonic() - self.started
        left = elapsed / done * max(total - done, 0) if done else float("nan")
        print(
            f"  [{done:3d}/{total}] {name:<32s} {elapsed:6.1f} s elapsed, ~{left:5.1f} s left",
            flush=True,
        )


def dead_nodes_error(suite: Suite) -> NodeDiedError | None:
    """A NodeDiedError naming each exited node, its exit code and its log tail; None if all run."""
    dead = suite.dead()
    if not dead:
        return None
    parts = []
    for name in dead:
        code = suite.processes[name].process.returncode
        how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit {code}"
        shared = suite.shares_process(name)
        if shared:
            how += f", in one process with {', '.join(shared)}"
        parts.append(f"{name} ({how}); its log ends:\n{suite.log_tail(name, 10)}")
    return NodeDiedError("node(s) died: " + "\n".join(parts))


def check_alive(suite: Suite) -> None:
    """The job's one liveness check: raise the :func:`dead_nodes_error` of ``suite`` if a node
    has died (called while waiting for the graph, for every answer and after each impact)."""
    error = dead_nodes_error(suite)
    if error is not None:
        raise error


class CheckedProgress(Progress):
    """Progress that also checks, after each impact, that every node is still running."""

    def __init__(self, suite: Suite) -> None:
        super().__init__()
        self.suite = suite

    def __call__(self, done: int, total: int, name: str) -> None:
        super().__call__(done, total, name)
        check_alive(self.suite)


def wait_for_graph(client: SuiteClient, suite: Suite, timeout: float = 30.0) -> list[str]:
    """Wait until the client discovers every suite node; return the names seen."""
    wanted = {spec.node_name for spec in SUITE_NODES}

    def seen() -> bool:
        check_alive(suite)
        return wanted <= set(client.get_node_names())

    if not wait_for(seen, timeout=timeout, period=0.1):
        raise SuiteError(
            f"nodes not discovered within {timeout:.0f} s: "
            f"{sorted(wanted - set(client.get_node_names()))}"
        )
    return sorted(wanted & set(client.get_node_names()))


def graph_only(client: SuiteClient, suite: Suite) -> int:
    """Start the nodes, show that they see each other, stop them (the workspace smoke job)."""
    names = wait_for_graph(client, suite)
    print(f"discovered nodes: {', '.join('/' + n for n in names)}")
    for group in suite.groups():
        proc = suite.processes[group[0].node_name]
        what = "+".join(spec.node_name for spec in group)
        print(
            f"  {what} ({proc.package}/{proc.executable}): pid {proc.pid}, running={proc.running()}"
        )
    return 0


def run_job(
    config: JobConfig, run_dir: Path, *, graph_only_check: bool = False, separate: bool = False
) -> JobOutcome:
    """Start the suite, run the configured experiments (or only :func:`graph_only` with
    ``graph_only_check``), stop the suite; never raises for a failed run (the outcome says).

    The simulator and the controller run in one process (:data:`PAIRED`, an
    ``impact_container``), the planner in its own; ``separate``: every node in its own.

    The run folder holds an :data:`INCOMPLETE` file until the report removes it."""
    (run_dir / INCOMPLETE).write_text("this run has not finished\n")
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    print(f"run folder: {run_dir}", flush=True)
    outcome = JobOutcome(config=config, run_dir=run_dir)
    recorder: McapRecorder | None = None
    runner: ExperimentRunner | None = None
    # A graph of the job's own: a free private DDS domain unless ROS_DOMAIN_ID names one.
    lease = lease_domain()
    os.environ["ROS_DOMAIN_ID"] = str(lease.domain)
    print(
        f"ROS domain {lease.domain}"
        + (
            f" (private, free; join it with ROS_DOMAIN_ID={lease.domain}; set ROS_DOMAIN_ID "
            "to choose one)"
            if lease.chosen
            else " (ROS_DOMAIN_ID)"
        ),
        flush=True,
    )
    with_discovery_profile(os.environ)  # before this process's participant exists
    # SIGINT stays a KeyboardInterrupt in this thread: the job, not rclpy, decides how to stop.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    suite = Suite(
        run_dir / "logs",
        suite_overrides(config),
        env=default_env(),
        composed=() if separate else PAIRED,
    )
    try:
        with suite:
            client = SuiteClient()
            client.health_check = partial(check_alive, suite)
            # the recorder takes ~33 000 messages a run: served from a kept wait set, not
            # rebuilt per message as rclpy's SingleThreadedExecutor does (a core of its own)
            executor = HotLoop()
            executor.add_node(client)
            with Spinner(executor):
                if graph_only_check:
                    outcome.code = graph_only(client, suite)
                    (run_dir / INCOMPLETE).unlink()
                    return outcome
                names = wait_for_graph(client, suite)
                print(f"nodes up: {', '.join('/' + n for n in names)}", flush=True)
                client.wait_for_services()
                recorder = McapRecorder(
                    run_dir / "recording.mcap",
                    {**{t: v[0] for t, v in RECORDED_TOPICS.items()}, **SCENE_TOPICS},
                )
                now = client.sim_time_ns()  # before the first impact: the 3-D panel has it
                recorder.write("/robot_description", client.wait_for_robot_description(), now, now)
                (run_dir / "csv").mkdir()
                runner = ExperimentRunner(
                    client, recorder, run_dir / "csv", config, CheckedProgress(suite)
                )
                print(
                    f"running {runner.total} impacts: {', '.join(config.experiments)}", flush=True
                )
                try:
                    outcome.results, outcome.seconds = run_experiments(runner)
                except (SuiteError, ValueError, RuntimeError) as exc:
                    # A dead node shows up as a timeout or a missed step: name the cause, while
                    # the suite still runs (stopping it ends every node).
                    dead = dead_nodes_error(suite)
                    if dead is None or isinstance(exc, NodeDiedError):
                        raise
                    raise NodeDiedError(f"{dead}\n(seen as {type(exc).__name__}: {exc})") from exc
            client.destroy_node()
        outcome.code = 0
    except KeyboardInterrupt:
        outcome.error, outcome.code = "interrupted (Ctrl-C)", 130
    except (SuiteError, ValueError, RuntimeError) as exc:
        outcome.error, outcome.code = f"{type(exc).__name__}: {exc}", 1
        print(f"error: {outcome.error}", file=sys.stderr, flush=True)
    finally:
        if runner is not None:
            runner.close()
            outcome.renders = runner.figures
        if recorder is not None:
            recorder.close()
        suite.stop()
        rclpy.try_shutdown()
        lease.release()
    if runner is not None and not outcome.results:
        for run in runner.runs:
            outcome.results.setdefault(run.experiment, []).append(run)
    outcome.counts = recorder.counts if recorder else {}
    outcome.skipped = runner.skipped if runner is not None else []
    if outcome.complete or outcome.results:
        outcome.claims = evaluate_claims(
            outcome.results, outcome.skipped, baseline=config.baseline_name
        )
    return outcome
