"""The main job: start the suite, plan, run impacts, record them, reproduce the paper's figures.

``python -m impact_bringup.main`` (``make run``) or ``ros2 run impact_bringup impact_experiments``.
Simulator, controller and planner run as separate processes; the simulator in lockstep, so the
results are deterministic and do not depend on machine load. Each run writes a new folder
``<output>/<UTC time>/`` with ``recording.mcap`` (with ``/robot_description`` and the 3-D scene
on ``/impact_sim/markers``), ``csv/<impact>.csv``, ``figures/*.png``, the Fig. 4 impacts as
``figures/fig4_impacts.gif``, ``summary.json`` and the nodes' logs; a folder whose run did not
finish keeps an ``INCOMPLETE`` file and ``"complete": false`` in ``summary.json``. The committed
copies in ``docs/`` change only with ``--docs`` (``make docs``), never with ``make run``.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import signal
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict
from datetime import UTC, datetime
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from impact_bringup.animation import write_fig4_animation
from impact_bringup.arm_scenario import (
    ArmExperimentRunner,
    arm_job_config,
    arm_suite_overrides,
    rename_baseline,
    write_arm_figures,
)
from impact_bringup.budget import budget_summary, budget_table, stability_summary
from impact_bringup.claims import evaluate_claims
from impact_bringup.client import RECORDED_TOPICS, SuiteClient, SuiteError
from impact_bringup.experiments import (
    EXPERIMENTS,
    ExperimentRunner,
    ImpactRun,
    JobConfig,
    SkippedImpact,
    run_experiments,
)
from impact_bringup.figures import write_figures
from impact_bringup.recording import McapRecorder
from impact_bringup.scene_recording import SCENE_TOPICS
from impact_bringup.suite import SUITE_NODES, Suite, default_env
from impact_common.background import Spinner, wait_for
from impact_dynamics import ArmModel
from impact_dynamics.null_space import NullSpacePlanner
from impact_dynamics.robots import DEFAULT_ROBOT, load_robot, robot_names
from impact_dynamics.self_motion import PlanningError, SelfMotionPlanner

INCOMPLETE = "INCOMPLETE"
#: Exit status for options the job refuses before starting anything (as argparse does).
EXIT_USAGE = 2

#: Options whose value is a comma-separated list of numbers.
VECTOR_OPTIONS = ("--wall-point", "--wall-normal", "--h1", "--h2", "--fig4-h1", "--test-q-deg")
#: A token that starts like a negative number ("-0.8,-0.6", "-.5"): an option's value, not an
#: option (argparse alone takes "-0.8,-0.6" for an unknown option).
_NEGATIVE_VALUE = re.compile(r"^-\.?\d")


def attach_negative_values(argv: Sequence[str]) -> list[str]:
    """``--opt -0.8,-0.6`` → ``--opt=-0.8,-0.6`` for the :data:`VECTOR_OPTIONS`."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        token = argv[i]
        if token in VECTOR_OPTIONS and i + 1 < len(argv) and _NEGATIVE_VALUE.match(argv[i + 1]):
            out.append(f"{token}={argv[i + 1]}")
            i += 2
        else:
            out.append(token)
            i += 1
    return out


def _floats(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from exc
    if not values or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return values


def _pair(text: str) -> tuple[float, float]:
    values = _floats(text)
    if len(values) != 2:
        raise argparse.ArgumentTypeError(f"expected two numbers X,Y, got {text!r}")
    return values  # type: ignore[return-value]


def _point(text: str) -> tuple[float, ...]:
    values = _floats(text)
    if len(values) not in (2, 3):
        raise argparse.ArgumentTypeError(
            f"expected two numbers X,Y (three X,Y,Z for a spatial arm), got {text!r}"
        )
    return values


def _triple(text: str) -> tuple[float, float, float]:
    values = _floats(text)
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected three numbers A,B,C, got {text!r}")
    return values  # type: ignore[return-value]


def _experiments(text: str) -> tuple[str, ...]:
    names = tuple(v.strip() for v in text.split(",") if v.strip())
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown experiment(s) {unknown}; choose from {', '.join(EXPERIMENTS)}"
        )
    return names


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Command-line options of the main job."""
    d = JobConfig()
    p = argparse.ArgumentParser(
        prog="impact_experiments",
        description="Start simulator, controller and planner as separate processes, plan the "
        "impact configuration, run impacts with impact control (simulator in lockstep), record "
        "them (MCAP + CSV) and reproduce the paper's Figures 4-8 with a summary of its claims.",
        epilog="Vector options take comma-separated numbers; negative components work in both "
        "spellings: --wall-normal -0.8,-0.6 or --wall-normal=-0.8,-0.6. Impacts whose "
        "configuration cannot reach the wall (e.g. the paper's test configuration against "
        "another wall) are skipped with the reason; a contact point the arm cannot reach is "
        "refused before anything starts.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "--experiments",
        type=_experiments,
        default=d.experiments,
        help=f"comma-separated subset of {','.join(EXPERIMENTS)}",
    )
    p.add_argument(
        "--robot",
        choices=robot_names(),
        default=DEFAULT_ROBOT,
        help="the arm: the paper's (Figs. 4-8) or another arm's scenario (panda: impacts on a "
        "table at the planner's configurations and the nominal one)",
    )
    p.add_argument(
        "--wall-point",
        type=_point,
        default=d.wall_point,
        help="contact point on the wall X,Y [m] (X,Y,Z for a spatial arm; default for another "
        "robot: its own, the Panda's table at 0.5,0,0.2)",
    )
    p.add_argument(
        "--wall-normal",
        type=_point,
        default=d.wall_normal,
        help="outward wall normal (toward the arm) NX,NY (NX,NY,NZ for a spatial arm; the "
        "Panda's default: 0,0,1)",
    )
    p.add_argument(
        "--test-q-deg",
        type=_triple,
        default=d.paper_q_deg,
        help="test configuration of Figs. 4-6 and the planner's baseline [deg]",
    )
    p.add_argument(
        "--approach-speed",
        type=float,
        default=d.approach_speed,
        help="tip speed into the wall at the reset, net motion only [m/s]",
    )
    p.add_argument("--h1", type=_floats, default=d.h1_values, help="h1 values of Fig. 6")
    p.add_argument("--h2", type=_floats, default=d.h2_values, help="h2 values of Fig. 5")
    p.add_argument("--fig4-h1", type=_floats, default=d.fig4_h1, help="h1 values of Fig. 4")
    p.add_argument("--fig5-h1", type=float, default=d.fig5_h1, help="h1 used in Fig. 5")
    p.add_argument("--fig6-h2", type=float, default=d.fig6_h2, help="h2 used in Fig. 6")
    p.add_argument(
        "--sweep-points",
        type=int,
        default=d.sweep_points,
        help="impacts per elbow branch along the self-motion (Figs. 7, 8)",
    )
    p.add_argument(
        "--duration", type=float, default=d.duration, help="sim time recorded per impact [s]"
    )
    p.add_argument("--output", type=Path, default=Path("results"), help="parent folder of runs")
    p.add_argument(
        "--docs",
        type=Path,
        default=None,
        help="also copy the figures to DOCS/figures and write DOCS/results.md (the README's "
        "copy; `make docs`)",
    )
    p.add_argument(
        "--graph-only",
        action="store_true",
        help="only start the three nodes, show that they see each other, stop them",
    )
    args = p.parse_args(attach_negative_values(sys.argv[1:] if argv is None else argv))
    if args.approach_speed <= 0 or not math.isfinite(args.approach_speed):
        p.error("--approach-speed must be > 0")
    if args.duration <= 0.005 or not math.isfinite(args.duration):
        p.error("--duration must be > 0.005 s")
    if args.sweep_points < 2:
        p.error("--sweep-points must be >= 2")
    if any(v < 0 for v in (*args.h1, *args.h2, *args.fig4_h1, args.fig5_h1, args.fig6_h2)):
        p.error("h1 and h2 values must be >= 0")
    if math.hypot(*args.wall_normal) < 1e-9:
        p.error("--wall-normal must be non-zero")
    dims = 2 if args.robot == DEFAULT_ROBOT else load_robot(args.robot).arm.m
    for name in ("wall_point", "wall_normal"):
        value = getattr(args, name)
        if args.robot != DEFAULT_ROBOT and value == getattr(d, name):
            setattr(args, name, None)  # the robot's own default
        elif len(value) != dims:
            p.error(f"--{name.replace('_', '-')} needs {dims} values for {args.robot}")
    return args


def config_from_args(args: argparse.Namespace) -> JobConfig:
    """The :class:`JobConfig` the options describe."""
    if getattr(args, "robot", DEFAULT_ROBOT) != DEFAULT_ROBOT:
        return arm_job_config(
            args.robot,
            wall_point=args.wall_point,
            wall_normal=args.wall_normal,
            approach_speed=args.approach_speed,
            duration=args.duration,
            sweep_points=args.sweep_points,
        )
    return JobConfig(
        experiments=args.experiments,
        wall_point=args.wall_point,
        wall_normal=args.wall_normal,
        approach_speed=args.approach_speed,
        fig4_h1=args.fig4_h1,
        h1_values=args.h1,
        h2_values=args.h2,
        fig5_h1=args.fig5_h1,
        fig6_h2=args.fig6_h2,
        sweep_points=args.sweep_points,
        duration=args.duration,
        paper_q_deg=args.test_q_deg,
    )


def unreachable_wall(config: JobConfig) -> str | None:
    """Why no configuration of the arm can touch the wall at its point, or None if one can.

    The planner's own search (pure, a few ms) over the self-motion of ``wall_point``: a point
    outside the workspace, or one every configuration of which leaves the joint limits or is
    singular, is refused.
    """
    if config.robot != DEFAULT_ROBOT:
        loaded = load_robot(config.robot)
        planner = NullSpacePlanner.from_arm(loaded.arm, config.kd)
    else:
        planner = SelfMotionPlanner.from_arm(ArmModel(), np.asarray(config.kd))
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
    """Parameters each node gets for the job (lockstep simulator on the configured wall)."""
    if config.robot != DEFAULT_ROBOT:
        return arm_suite_overrides(config)
    return {
        "impact_sim": {
            "mode": "lockstep",
            "command_reliability": "reliable",
            "lockstep_timeout": 1.0,
            "wall_point": list(config.wall_point),
            "wall_normal": list(config.wall_normal),
            "wall_stiffness": config.wall_stiffness,
            "approach_speed": config.approach_speed,
            "publish_period": config.control_period,
        },
        # Always on: the command is a function of the state alone (no contact-gate history
        # carried from one impact to the next), as in the paper's tests, which start at the wall.
        "impact_controller": {
            "use_sim_time": True,
            "kd": list(config.kd),
            "activation": "always",
            "wall_stiffness": config.wall_stiffness,
            "control_period": config.control_period,
        },
        "impact_planner": {"kd": list(config.kd), "wall_stiffness": config.wall_stiffness},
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


def dead_nodes_error(suite: Suite) -> SuiteError | None:
    """A SuiteError naming each exited node, its exit code and its log tail; None if all run."""
    dead = suite.dead()
    if not dead:
        return None
    parts = []
    for name in dead:
        code = suite.processes[name].process.returncode
        how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit {code}"
        parts.append(f"{name} ({how}); its log ends:\n{suite.log_tail(name, 10)}")
    return SuiteError("node(s) died mid-run: " + "\n".join(parts))


def check_alive(suite: Suite) -> None:
    """Raise the :func:`dead_nodes_error` of ``suite`` if a node has died."""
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
        if suite.dead():
            raise SuiteError(
                f"node(s) exited: {suite.dead()}\n"
                + "\n".join(suite.log_tail(n) for n in suite.dead())
            )
        return wanted <= set(client.get_node_names())

    if not wait_for(seen, timeout=timeout, period=0.1):
        raise SuiteError(
            f"nodes not discovered within {timeout:.0f} s: "
            f"{sorted(wanted - set(client.get_node_names()))}"
        )
    return sorted(wanted & set(client.get_node_names()))


def table_lines(
    results: dict[str, list[ImpactRun]], skipped: Sequence[SkippedImpact] = ()
) -> list[str]:
    """The measured (and predicted) numbers of every impact, then the skipped ones and why."""
    head = (
        f"{'impact':<34s} {'h1':>6s} {'h2':>6s} {'peak [mm]':>10s} {'linear [mm]':>11s} "
        f"{'1-D [mm]':>9s} {'force [N]':>9s} {'contact [ms]':>12s} {'a_x [1/s]':>9s}"
    )
    lines = [head, "-" * len(head)]
    for runs in results.values():
        for r in runs:
            m = r.metrics
            pred = r.predicted.get("peak_penetration", float("nan"))
            linear = r.predicted_linear.get("peak_penetration", float("nan"))
            contact = f"{m.contact_duration * 1e3:12.2f}" if m.separated else f"{'stays in':>12s}"
            lines.append(
                f"{r.name:<34s} {r.h1:6g} {r.h2:6g} {m.peak_penetration * 1e3:10.4f} "
                f"{linear * 1e3:11.4f} {pred * 1e3:9.4f} {m.peak_force:9.2f} {contact} "
                f"{r.indices['a_x']:9.2f}"
            )
    for skip in skipped:
        lines.append(f"{skip.name:<34s} skipped: {skip.reason}")
    return lines


def write_summary(
    run_dir: Path,
    config: JobConfig,
    results: dict[str, list[ImpactRun]],
    seconds: dict[str, float],
    *,
    complete: bool,
    error: str | None,
    counts: dict[str, int],
    skipped: Sequence[SkippedImpact] = (),
) -> Path:
    """``summary.json``: parameters, each impact's numbers, the skipped impacts and why, the
    claims, completeness."""
    summary = {
        "complete": complete,
        "error": error,
        "config": asdict(config),
        "seconds": seconds,
        "recording": {"file": str(run_dir / "recording.mcap"), "messages": counts},
        "experiments": {name: [r.summary() for r in runs] for name, runs in results.items()},
        "skipped": [skip.summary() for skip in skipped],
        "claims": evaluate_claims(results, skipped) if complete or results else [],
        "stability": stability_summary(results),
        "error_budget_1d": budget_summary(results),
    }
    path = run_dir / "summary.json"
    path.write_text(json.dumps(summary, indent=2, default=str))
    return path


def write_docs(
    docs: Path,
    run_dir: Path,
    figures: list[Path],
    lines: list[str],
    claims: list[dict[str, Any]],
    seconds: float,
    budget_lines: list[str] | None = None,
) -> None:
    """Copy the figures to ``docs/figures`` and write ``docs/results.md`` (the README's copy)."""
    (docs / "figures").mkdir(parents=True, exist_ok=True)
    for png in figures:
        shutil.copyfile(png, docs / "figures" / png.name)
    verdicts = "\n".join(f"- **{c['verdict']}**: {c['claim']}. {c['evidence']}" for c in claims)
    images = "\n\n".join(f"![{p.stem}](figures/{p.name})" for p in figures)
    budget = "\n".join(budget_lines or ["(no impacts)"])
    (docs / "results.md").write_text(
        f"# Results of the main job\n\nRun `{run_dir.name}` ({seconds:.0f} s), regenerated by "
        f"`make docs`.\n\n## Impacts\n\n```\n" + "\n".join(lines) + "\n```\n\n"
        "Peaks are the simulator's within-step peaks (exact, not sampled); `linear` is the "
        "sampled linear impact model (impact_dynamics.sampled_impact), `1-D` the paper's "
        "eq. 35.\n\n"
        f"## The paper's claims\n\n{verdicts}\n\n"
        "## Why the 1-D model misses: its error split into causes\n\n"
        "Each column is the change of the predicted peak, relative to the simulated one, when "
        "one effect of the linear model is switched off after the one before: `hold` (the "
        "torque held over each 1 ms period → the continuous law), `null` (the null motion "
        "driven by the null damping → h2 = 0), `sliding` (the tip's motion along the "
        "frictionless wall → eq. 35); `rest` is what the linearisation leaves out (simulated "
        "vs linear model). They add up to the 1-D model's error.\n\n"
        f"```\n{budget}\n```\n\n## Figures\n\n{images}\n"
    )


def graph_only(client: SuiteClient, suite: Suite) -> int:
    """Start the nodes, show that they see each other, stop them (the workspace smoke job)."""
    names = wait_for_graph(client, suite)
    print(f"discovered nodes: {', '.join('/' + n for n in names)}")
    for spec in SUITE_NODES:
        proc = suite.processes[spec.node_name]
        print(f"  {spec.package}/{spec.executable}: pid {proc.pid}, running={proc.running()}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the main job; exit code 0 on success, 1 on failure, 130 on Ctrl-C."""
    args = parse_args(argv)
    config = config_from_args(args)
    refused = unreachable_wall(config)
    if refused is not None:
        print(
            f"error: the arm cannot touch the wall at --wall-point "
            f"{','.join(f'{v:g}' for v in config.wall_point)} (normal "
            f"{','.join(f'{v:g}' for v in config.wall_normal)}): {refused}",
            file=sys.stderr,
        )
        return EXIT_USAGE
    run_dir = new_run_dir(args.output)
    (run_dir / INCOMPLETE).write_text("this run has not finished\n")
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    print(f"run folder: {run_dir}", flush=True)
    results: dict[str, list[ImpactRun]] = {}
    seconds: dict[str, float] = {}
    error: str | None = None
    code = 1
    recorder: McapRecorder | None = None
    runner: ExperimentRunner | None = None
    started = time.monotonic()
    # SIGINT stays a KeyboardInterrupt in this thread: the job, not rclpy, decides how to stop.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    suite = Suite(run_dir / "logs", suite_overrides(config), env=default_env())
    try:
        with suite:
            client = SuiteClient()
            client.health_check = partial(check_alive, suite)
            executor = SingleThreadedExecutor()
            executor.add_node(client)
            with Spinner(executor):
                if args.graph_only:
                    code = graph_only(client, suite)
                    (run_dir / INCOMPLETE).unlink()
                    return code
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
                runner_class = (
                    ExperimentRunner if config.robot == DEFAULT_ROBOT else ArmExperimentRunner
                )
                runner = runner_class(
                    client, recorder, run_dir / "csv", config, CheckedProgress(suite)
                )
                print(
                    f"running {runner.total} impacts: {', '.join(config.experiments)}", flush=True
                )
                try:
                    results, seconds = run_experiments(runner)
                except (SuiteError, ValueError, RuntimeError) as exc:
                    # A dead node shows up as a timeout or a missed step: name the cause, while
                    # the suite still runs (stopping it ends every node).
                    dead = dead_nodes_error(suite)
                    if dead is None or str(exc).startswith("node(s) died"):
                        raise
                    raise SuiteError(f"{dead}\n(seen as {type(exc).__name__}: {exc})") from exc
            client.destroy_node()
        code = 0
    except KeyboardInterrupt:
        error, code = "interrupted (Ctrl-C)", 130
    except (SuiteError, ValueError, RuntimeError) as exc:
        error, code = f"{type(exc).__name__}: {exc}", 1
        print(f"error: {error}", file=sys.stderr, flush=True)
    finally:
        if recorder is not None:
            recorder.close()
        suite.stop()
        rclpy.try_shutdown()
    if args.graph_only:
        return code
    if runner is not None and not results:
        results = {}
        for run in runner.runs:
            results.setdefault(run.experiment, []).append(run)
    counts = recorder.counts if recorder else {}
    skipped = runner.skipped if runner is not None else []
    other_arm = config.robot != DEFAULT_ROBOT
    if other_arm:
        figures = write_arm_figures(results, run_dir / "figures", config.robot) if results else []
    else:
        figures = write_figures(results, run_dir / "figures") if results else []
        animation = write_fig4_animation(results, config, run_dir / "figures")
        if animation is not None:
            figures.append(animation)
    summary = write_summary(
        run_dir,
        config,
        results,
        seconds,
        complete=code == 0,
        error=error,
        counts=counts,
        skipped=skipped,
    )
    if code == 0:
        (run_dir / INCOMPLETE).unlink()
    claims = json.loads(summary.read_text())["claims"]
    if other_arm:
        claims = rename_baseline(claims)
    lines = table_lines(results, skipped)
    print()
    print("\n".join(lines))
    print()
    for c in claims:
        print(f"  [{c['verdict']:>10s}] {c['claim']}\n               {c['evidence']}")
    print()
    print("\n".join(budget_table(results)))
    if args.docs and code == 0:
        # another arm's copy goes beside the paper arm's, in docs/<robot>/
        docs = args.docs / config.robot if other_arm else args.docs
        write_docs(
            docs,
            run_dir,
            figures,
            lines,
            claims,
            time.monotonic() - started,
            budget_table(results),
        )
    print()
    status = "complete" if code == 0 else f"INCOMPLETE ({error})"
    print(f"run {status} in {time.monotonic() - started:.1f} s")
    print(f"  folder:    {run_dir}")
    print(f"  recording: {run_dir / 'recording.mcap'} ({sum(counts.values())} messages)")
    csv_files = len(list((run_dir / "csv").glob("*.csv"))) if (run_dir / "csv").exists() else 0
    print(f"  csv:       {run_dir / 'csv'} ({csv_files} files)")
    print(f"  figures:   {', '.join(p.name for p in figures) or 'none'}")
    print(f"  summary:   {summary}")
    print(f"  logs:      {run_dir / 'logs'}")
    return code


if __name__ == "__main__":
    sys.exit(main())
