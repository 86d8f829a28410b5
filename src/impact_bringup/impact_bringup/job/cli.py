"""The main job's command line: options, their checks, and the :class:`JobConfig` they describe."""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Sequence
from pathlib import Path

from impact_bringup.job.config import job_arm
from impact_bringup.job.experiments import EXPERIMENTS, JobConfig
from impact_dynamics.conditions import ACTIVATIONS
from impact_dynamics.model.body_regions import body_region
from impact_dynamics.model.robots import DEFAULT_ROBOT, robot_names
from impact_dynamics.planning.plan_request import REQUEST_RANGES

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


def _point(text: str) -> tuple[float, ...]:
    values = _floats(text)
    if len(values) not in (2, 3):
        raise argparse.ArgumentTypeError(
            f"expected two numbers X,Y (three X,Y,Z for a spatial arm), got {text!r}"
        )
    return values


def _experiments(text: str) -> tuple[str, ...]:
    names = tuple(v.strip() for v in text.split(",") if v.strip())
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown experiment(s) {unknown}; choose from {', '.join(EXPERIMENTS)}"
        )
    return names


#: The job's process layouts (``--processes``; :func:`impact_bringup.job.run.run_job`).
PROCESS_LAYOUTS = ("paired", "separate")


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Command-line options of the main job."""
    d = JobConfig()
    p = argparse.ArgumentParser(
        prog="impact_experiments",
        description="Start simulator, controller and planner (the simulator and the controller "
        "in one process unless --processes separate), plan the impact configuration, run "
        "impacts with impact control (simulator in lockstep), record them (MCAP + CSV) and "
        "reproduce the paper's Figures 4-8 with a summary of its claims.",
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
        help="the arm; every arm runs the same experiments (panda: impacts on a table at its "
        "nominal configuration and the planner's)",
    )
    # (option, type, default, help) of the options that take one value
    valued: tuple[tuple[str, object, object, str], ...] = (
        (
            "--wall-point",
            _point,
            None,
            "contact point on the wall X,Y [m] (X,Y,Z for a spatial arm; default: the robot's "
            f"own, {','.join(f'{v:g}' for v in d.wall_point)} for {DEFAULT_ROBOT}, the "
            "Panda's table at 0.5,0,0.2)",
        ),
        (
            "--wall-normal",
            _point,
            None,
            "outward wall normal (toward the arm) NX,NY (NX,NY,NZ for a spatial arm; default: "
            f"the robot's own, {','.join(f'{v:g}' for v in d.wall_normal)} for {DEFAULT_ROBOT}, "
            "0,0,1 for the Panda)",
        ),
        (
            "--test-q-deg",
            _floats,
            None,
            "test posture of Figs. 4-6 and the planner's baseline [deg], one angle per joint, "
            "brought onto the contact point by inverse kinematics (default: the robot's, the "
            "paper's 60,-60,-60 for paper_3r)",
        ),
        (
            "--approach-speed",
            float,
            d.approach_speed,
            "tip speed into the wall at the reset, net motion only [m/s]",
        ),
        ("--h1", _floats, d.h1_values, "h1 values of Fig. 6"),
        ("--h2", _floats, d.h2_values, "h2 values of Fig. 5"),
        ("--fig4-h1", _floats, d.fig4_h1, "h1 values of Fig. 4"),
        ("--fig5-h1", float, d.fig5_h1, "h1 used in Fig. 5"),
        ("--fig6-h2", float, d.fig6_h2, "h2 used in Fig. 6"),
        (
            "--sweep-points",
            int,
            d.sweep_points,
            "impacts per elbow branch along the self-motion (Figs. 7, 8)",
        ),
        ("--duration", float, d.duration, "sim time recorded per impact [s]"),
        (
            "--control-period",
            float,
            d.control_period,
            "the controller's period = the simulator's publish period [s] (the torque is held "
            "that long; 1e-3, 5e-4, 2.5e-4, ... dividing into the 1e-4 s substep)",
        ),
        (
            "--gravity",
            _floats,
            None,
            "gravity in the world GX,GY,GZ [m/s^2]: the simulator's, compensated by the "
            "controller, in the planner's and the job's predictions (default: the robot's job "
            "gravity, 0,0,0 for the planar arms, 0,0,-9.81 for the Panda)",
        ),
    )
    for option, kind, default, text in valued:
        p.add_argument(option, type=kind, default=default, help=text)
    p.add_argument(
        "--force-limit",
        type=float,
        default=d.force_limit,
        help="the safe_speed experiment's F_max [N] (ISO/TS 15066's hand, an example value)",
    )
    p.add_argument(
        "--region",
        default="",
        help="a body region of config/body_regions.yaml: its transient force is F_max and its "
        "stiffness the wall's K_e for the whole job",
    )
    p.add_argument(
        "--activation",
        choices=ACTIVATIONS,
        default=d.activation,
        help="the controller's gate for every impact: always (the paper's analysis: damping "
        "from the first sample) or on_contact (the controller's default: the first period in "
        "the wall undamped); the other_gate experiment runs the other one beside it",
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
        "--processes",
        choices=PROCESS_LAYOUTS,
        default=PROCESS_LAYOUTS[0],
        help="paired: the simulator and the controller in one impact_container process (the "
        "lockstep hand-over without a wake-up of another process), the planner in its own; "
        "separate: each node in a process of its own, as three `ros2 run`s (the same impacts)",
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
    low, high = REQUEST_RANGES["force_limit"]  # the planner's
    if not (math.isfinite(args.force_limit) and low <= args.force_limit <= high):
        p.error(f"--force-limit must be in [{low:g}, {high:g}] N")
    if args.region:
        try:
            region = body_region(args.region)
        except ValueError as exc:
            p.error(str(exc))
        args.force_limit, args.wall_stiffness = region.force_transient, region.stiffness
    else:
        args.wall_stiffness = None
    if not (math.isfinite(args.control_period) and args.control_period > 0):
        p.error("--control-period must be > 0 s")
    if args.gravity is not None and (
        len(args.gravity) != 3 or not all(math.isfinite(g) for g in args.gravity)
    ):
        p.error("--gravity needs 3 finite numbers GX,GY,GZ [m/s^2]")
    if args.wall_normal is not None and math.hypot(*args.wall_normal) < 1e-9:
        p.error("--wall-normal must be non-zero")
    arm = job_arm(args.robot)
    for name, size in (("wall_point", arm.m), ("wall_normal", arm.m), ("test_q_deg", arm.n)):
        value = getattr(args, name)
        if value is not None and len(value) != size:
            p.error(f"--{name.replace('_', '-')} needs {size} values for {args.robot}")
    return args


def config_from_args(args: argparse.Namespace) -> JobConfig:
    """The :class:`JobConfig` the options describe (the robot's own values where an option
    is left out)."""
    test_q = args.test_q_deg
    return JobConfig.for_robot(
        getattr(args, "robot", DEFAULT_ROBOT),
        experiments=args.experiments,
        wall_point=args.wall_point,
        wall_normal=args.wall_normal,
        test_q=tuple(math.radians(v) for v in test_q) if test_q is not None else None,
        approach_speed=args.approach_speed,
        duration=args.duration,
        sweep_points=args.sweep_points,
        fig4_h1=args.fig4_h1,
        h1_values=args.h1,
        h2_values=args.h2,
        fig5_h1=args.fig5_h1,
        fig6_h2=args.fig6_h2,
        control_period=getattr(args, "control_period", None),
        force_limit=getattr(args, "force_limit", None),
        wall_stiffness=getattr(args, "wall_stiffness", None),
        activation=getattr(args, "activation", None),
        gravity=None if getattr(args, "gravity", None) is None else tuple(args.gravity),
    )
