"""Impact maps at scale: plan and simulate an impact at every point of a surface.

``python -m impact_bringup.study`` (``make study``) or ``ros2 run impact_bringup impact_study``.
For an arm (``--robot``, or ``--urdf`` and ``--tip-frame``) and a surface (a rectangle on a
plane: ``--center``, ``--normal``, ``--size``, ``--grid``; or ``--points`` a CSV of points and
normals, :mod:`impact_bringup.study.surface`) every point is one independent case
(:mod:`impact_bringup.study.case`): the planner's a_x and least-penetration plans and the
nominal configuration (``--posture-deg`` onto the point), each simulated in lockstep with the
controller's law in one process. The cases run on Dask distributed
(:mod:`impact_bringup.study.engine`): a local cluster of ``--workers`` processes (default: the
machine's cores), or ``--address`` a running scheduler (``tls://`` with ``--tls-ca-file``,
``--tls-cert``, ``--tls-key`` or Dask's TLS config: :mod:`impact_bringup.study.cluster`). Results
go to ``<out>/results.csv`` as cases finish (:mod:`impact_bringup.study.store`): a rerun does only
what is missing. Then the heat maps and the summary (:mod:`impact_bringup.study.report`) go to
``<out>`` (and ``--docs``). A cluster that cannot be reached or goes away mid-study (the
scheduler, or every worker for ``--worker-timeout`` s) is reported in one line: what happened,
the rows kept and the command that resumes the study.

Exit code 0 when every case finished, 1 when some raised or the cluster went away (rerun to
retry or resume), 2 for bad input (nothing started).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from impact_bringup.study.case import CRITERIA, DEFAULT_CRITERIA, StudySpec
from impact_bringup.study.cluster import resume_command, tls_security
from impact_bringup.study.engine import ClusterError, StudyEngine, StudyRun
from impact_bringup.study.progress import ProgressBar
from impact_bringup.study.report import summary, write_maps, write_summary
from impact_bringup.study.store import ResultStore, StoreError
from impact_bringup.study.surface import StudyPoint, SurfaceError, csv_points, plane_grid
from impact_dynamics.conditions import ACTIVATIONS
from impact_dynamics.model.body_regions import body_region
from impact_dynamics.model.robots import ROBOTS, load_robot
from impact_dynamics.planning.plan_request import REQUEST_RANGES

EXIT_FAILED, EXIT_USAGE = 1, 2


def parser() -> argparse.ArgumentParser:
    """The command's options."""
    p = argparse.ArgumentParser(prog="impact_study", description=__doc__.split("\n\n")[0])
    arm = p.add_argument_group("arm")
    arm.add_argument("--robot", default="panda", choices=list(ROBOTS))
    arm.add_argument("--urdf", default="", help="another arm's URDF (with --tip-frame)")
    arm.add_argument("--tip-frame", default="", help="the tip frame ('' = the robot's)")
    arm.add_argument(
        "--posture-deg",
        type=float,
        nargs="+",
        default=None,
        help="the nominal posture [deg] (default: the robot's nominal one)",
    )
    surf = p.add_argument_group("surface (a plane's rectangle, or --points)")
    surf.add_argument("--center", type=float, nargs="+", help="[m] (default: the robot's wall)")
    surf.add_argument("--normal", type=float, nargs="+", help="outward, toward the arm")
    surf.add_argument(
        "--size",
        type=float,
        nargs=2,
        default=(0.4, 0.4),
        metavar=("W", "H"),
        help="the rectangle [m] along e1, e2",
    )
    surf.add_argument("--grid", type=int, nargs=2, default=(20, 20), metavar=("NU", "NV"))
    surf.add_argument("--axis", type=float, nargs=3, default=None, help="e1's direction")
    surf.add_argument("--points", default="", help="CSV with x,y,z,nx,ny,nz (planar: x,y,nx,ny)")
    case = p.add_argument_group("each case")
    case.add_argument(
        "--criteria",
        nargs="+",
        default=None,
        choices=CRITERIA,
        help="the plans (default: a_x and peak_penetration, and with a force "
        "limit max_approach_speed)",
    )
    case.add_argument("--h1", type=float, default=1.0)
    case.add_argument("--h2", type=float, default=1.0)
    case.add_argument("--approach-speed", type=float, default=0.1, help="[m/s]")
    case.add_argument(
        "--starts", type=int, default=StudySpec.starts, help="planner starts (searched self-motion)"
    )
    case.add_argument("--duration", type=float, default=0.1, help="simulated window [s]")
    case.add_argument(
        "--activation",
        default="always",
        choices=ACTIVATIONS,
        help="the controller's gate (on_contact: its default, the first period "
        "in the wall undamped)",
    )
    case.add_argument(
        "--gravity",
        type=float,
        nargs=3,
        default=None,
        metavar=("GX", "GY", "GZ"),
        help="[m/s^2], compensated (default: the robot's, 0 0 -9.81 for the Panda)",
    )
    case.add_argument(
        "--control-period",
        type=float,
        default=StudySpec.control_period,
        help="the controller's period [s]",
    )
    case.add_argument(
        "--wall-stiffness",
        type=float,
        default=StudySpec.wall_stiffness,
        help="the wall's K_e [N/m] (a body region's k with --region)",
    )
    case.add_argument(
        "--force-limit",
        type=float,
        default=None,
        help="F_max [N]: each plan's and the nominal posture's safe approach speed "
        "and the speed maps (a body region's transient force with --region)",
    )
    case.add_argument(
        "--region",
        default="",
        help="a body region of config/body_regions.yaml (ISO/TS 15066 example "
        "values): its transient force, stiffness and mass",
    )
    run = p.add_argument_group("run")
    run.add_argument("--out", default="", help="results folder (default results/study-<robot>)")
    run.add_argument(
        "--address", default="", help="a running Dask scheduler (tcp://host:8786, tls://…)"
    )
    run.add_argument("--tls-ca-file", default="", help="tls://: the CA of the scheduler's cert")
    run.add_argument("--tls-cert", default="", help="tls://: this client's certificate (PEM)")
    run.add_argument("--tls-key", default="", help="tls://: its key (PEM; '' when in --tls-cert)")
    run.add_argument(
        "--worker-timeout",
        type=float,
        default=60.0,
        help="[s] without a worker before the study stops (resumable)",
    )
    run.add_argument("--workers", type=int, default=None, help="local cluster processes")
    run.add_argument("--docs", default="", help="also copy the maps and summary here")
    return p  # fmt: skip


def spec_from_args(args: argparse.Namespace) -> StudySpec:
    """The study's :class:`StudySpec` from the options."""
    posture = tuple(math.radians(v) for v in args.posture_deg) if args.posture_deg else ()
    force_limit, stiffness, body_mass = args.force_limit, args.wall_stiffness, math.inf
    if args.region:
        region = body_region(args.region)  # ValueError: unknown
        force_limit = region.force_transient if force_limit is None else force_limit
        stiffness, body_mass = region.stiffness, region.mass
    force_limit = math.nan if force_limit is None else float(force_limit)
    low, high = REQUEST_RANGES["force_limit"]  # the planner's
    if not (math.isnan(force_limit) or low <= force_limit <= high):
        raise ValueError(f"--force-limit must be in [{low:g}, {high:g}] N, got {force_limit!r}")
    criteria = args.criteria or [
        *DEFAULT_CRITERIA,
        *(() if math.isnan(force_limit) else ("max_approach_speed",)),
    ]
    return StudySpec(
        robot=args.robot,
        urdf_path=args.urdf,
        tip_frame=args.tip_frame,
        posture=posture,
        criteria=tuple(dict.fromkeys(criteria)),
        wall_stiffness=float(stiffness),
        force_limit=force_limit,
        body_mass=body_mass,
        h1=args.h1,
        h2=args.h2,
        approach_speed=args.approach_speed,
        duration=args.duration,
        starts=args.starts,
        activation=args.activation,
        gravity=None if args.gravity is None else tuple(args.gravity),
        control_period=args.control_period,
    )


def points_from_args(args: argparse.Namespace) -> list[StudyPoint]:
    """The surface's points (the robot's default wall where --center/--normal are left out).

    Raises:
        SurfaceError: a bad surface.
    """
    loaded = load_robot(args.robot, urdf_path=args.urdf or None, tip_frame=args.tip_frame)
    dims = loaded.arm.m
    if args.points:
        return csv_points(args.points, dims)
    center = args.center or loaded.description.wall_point
    normal = args.normal or loaded.description.wall_normal
    return plane_grid(center, normal, args.size, args.grid, axis=args.axis)


def run_study(
    spec: StudySpec,
    points: Sequence[StudyPoint],
    out: Path,
    *,
    address: str = "",
    workers: int | None = None,
    security: Any = None,
    worker_timeout: float = 60.0,
    engine: StudyEngine | None = None,
    quiet: bool = False,
    on_row: Callable[[int, int], None] | None = None,
) -> tuple[ResultStore, StudyRun]:
    """Run the missing cases of a study into ``out`` and sort its table.

    Starts a local cluster (or joins ``address``, with ``security`` for ``tls://``) only when a
    case is missing; ``engine``: an engine already running (its caller closes it);
    ``on_row(done, total)`` after each row (and the progress bar unless ``quiet``). A cluster
    that cannot be reached or goes away: :attr:`StudyRun.lost` (the rows so far kept).
    """
    store = ResultStore(out, spec.columns(), {**asdict(spec), "key": spec.key(),
                                              "points": len(points)})  # fmt: skip
    todo = sum(p.case_id not in store.done for p in points)
    result = StudyRun(failed={})
    if todo:
        bar = None if quiet else ProgressBar(len(points), len(points) - todo)

        def each_row(done: int, total: int) -> None:
            if bar is not None:
                bar(done, total)
            if on_row is not None:
                on_row(done, total)

        try:
            if engine is not None:
                result = engine.run(spec, points, store, each_row)
            else:
                with StudyEngine(address or None, workers, security=security,
                                 worker_timeout=worker_timeout) as own:  # fmt: skip
                    result = own.run(spec, points, store, each_row)
        except ClusterError as exc:
            result.lost = str(exc)
        if bar is not None:
            bar.end()
    store.finish([p.case_id for p in points])
    return store, result


def main(argv: Sequence[str] | None = None) -> int:
    """The command (see the module); returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser().parse_args(argv)
    try:
        spec = spec_from_args(args)
        points = points_from_args(args)
        security = tls_security(args.address, args.tls_ca_file, args.tls_cert, args.tls_key)
        if not args.worker_timeout > 0:
            raise ValueError(f"--worker-timeout must be > 0 s, got {args.worker_timeout!r}")
    except (SurfaceError, ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    out = Path(args.out or f"results/study-{args.robot}")
    try:
        store, result = run_study(
            spec, points, out, address=args.address, workers=args.workers,
            security=security, worker_timeout=args.worker_timeout,
        )  # fmt: skip
    except StoreError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    rows = store.rows()
    for case, error in sorted((result.failed or {}).items()):
        print(f"failed: {case}: {error}", file=sys.stderr)
    if result.lost:
        where = (
            f" a scheduler at {args.address} again (or another --address)" if args.address else ""
        )
        print(f"error: {result.lost}; {len(rows)}/{len(points)} rows kept in "
              f"{store.path.resolve()}; resume (the finished rows are skipped) with{where}: "
              f"{resume_command(argv)}", file=sys.stderr)  # fmt: skip
        return EXIT_FAILED
    info = summary(rows, spec.criteria)
    name = f"study_{args.robot}"
    written = write_maps(rows, spec.criteria, out, name) + write_summary(info, out)
    if args.docs:
        docs = Path(args.docs)
        write_maps(rows, spec.criteria, docs, name)
        write_summary(info, docs)
    print(f"{len(rows)}/{len(points)} cases in {store.path} ({result.computed} computed now, "
          f"{result.rate:.2f} cases/s); {', '.join(str(p) for p in written)}")  # fmt: skip
    return EXIT_FAILED if result.failed else 0


if __name__ == "__main__":
    sys.exit(main())
