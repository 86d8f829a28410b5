"""Impact maps at scale: plan and simulate an impact at every point of a surface.

``python -m impact_bringup.study`` (``make study``) or ``ros2 run impact_bringup impact_study``.
For an arm (``--robot``, or ``--urdf`` and ``--tip-frame``) and a surface (a rectangle on a
plane: ``--center``, ``--normal``, ``--size``, ``--grid``; or ``--points`` a CSV of points and
normals, :mod:`impact_bringup.study_surface`) every point is one independent case
(:mod:`impact_bringup.study_case`): the planner's a_x and least-penetration plans and the
nominal configuration (``--posture-deg`` onto the point), each simulated in lockstep with the
controller's law in one process. The cases run on Dask distributed
(:mod:`impact_bringup.study_engine`): a local cluster of ``--workers`` processes (default: the
machine's cores), or ``--address`` a running scheduler. Results go to ``<out>/results.csv`` as
cases finish (:mod:`impact_bringup.study_store`): a rerun does only what is missing. Then the
heat maps and the summary (:mod:`impact_bringup.study_report`) go to ``<out>`` (and ``--docs``).

Exit code 0 when every case finished, 1 when some raised (rerun to retry them), 2 for bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path

from impact_bringup.study_case import CRITERIA, StudySpec
from impact_bringup.study_engine import StudyEngine, StudyRun
from impact_bringup.study_progress import ProgressBar
from impact_bringup.study_report import summary, write_maps, write_summary
from impact_bringup.study_store import ResultStore, StoreError
from impact_bringup.study_surface import StudyPoint, SurfaceError, csv_points, plane_grid
from impact_dynamics.model.robots import ROBOTS, load_robot

EXIT_FAILED, EXIT_USAGE = 1, 2


def parser() -> argparse.ArgumentParser:
    """The command's options."""
    p = argparse.ArgumentParser(prog="impact_study", description=__doc__.split("\n\n")[0])
    arm = p.add_argument_group("arm")
    arm.add_argument("--robot", default="panda", choices=list(ROBOTS))
    arm.add_argument("--urdf", default="", help="another arm's URDF (with --tip-frame)")
    arm.add_argument("--tip-frame", default="", help="the tip frame ('' = the robot's)")
    arm.add_argument("--posture-deg", type=float, nargs="+", default=None,
                     help="the nominal posture [deg] (default: the robot's nominal one)")
    surf = p.add_argument_group("surface (a plane's rectangle, or --points)")
    surf.add_argument("--center", type=float, nargs="+", help="[m] (default: the robot's wall)")
    surf.add_argument("--normal", type=float, nargs="+", help="outward, toward the arm")
    surf.add_argument("--size", type=float, nargs=2, default=(0.4, 0.4), metavar=("W", "H"),
                      help="the rectangle [m] along e1, e2")
    surf.add_argument("--grid", type=int, nargs=2, default=(20, 20), metavar=("NU", "NV"))
    surf.add_argument("--axis", type=float, nargs=3, default=None, help="e1's direction")
    surf.add_argument("--points", default="", help="CSV with x,y,z,nx,ny,nz (planar: x,y,nx,ny)")
    case = p.add_argument_group("each case")
    case.add_argument("--criteria", nargs="+", default=list(CRITERIA), choices=CRITERIA)
    case.add_argument("--h1", type=float, default=1.0)
    case.add_argument("--h2", type=float, default=1.0)
    case.add_argument("--approach-speed", type=float, default=0.1, help="[m/s]")
    case.add_argument("--starts", type=int, default=StudySpec.starts,
                      help="planner starts (searched self-motion)")
    case.add_argument("--duration", type=float, default=0.1, help="simulated window [s]")
    run = p.add_argument_group("run")
    run.add_argument("--out", default="", help="results folder (default results/study-<robot>)")
    run.add_argument("--address", default="", help="a running Dask scheduler (tcp://host:8786)")
    run.add_argument("--workers", type=int, default=None, help="local cluster processes")
    run.add_argument("--docs", default="", help="also copy the maps and summary here")
    return p  # fmt: skip


def spec_from_args(args: argparse.Namespace) -> StudySpec:
    """The study's :class:`StudySpec` from the options."""
    posture = tuple(math.radians(v) for v in args.posture_deg) if args.posture_deg else ()
    return StudySpec(
        robot=args.robot,
        urdf_path=args.urdf,
        tip_frame=args.tip_frame,
        posture=posture,
        criteria=tuple(dict.fromkeys(args.criteria)),
        h1=args.h1,
        h2=args.h2,
        approach_speed=args.approach_speed,
        duration=args.duration,
        starts=args.starts,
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
    engine: StudyEngine | None = None,
    quiet: bool = False,
    on_row: Callable[[int, int], None] | None = None,
) -> tuple[ResultStore, StudyRun]:
    """Run the missing cases of a study into ``out`` and sort its table.

    Starts a local cluster (or joins ``address``) only when a case is missing; ``engine``: an
    engine already running (its caller closes it); ``on_row(done, total)`` after each row (and
    the progress bar unless ``quiet``).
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

        if engine is not None:
            result = engine.run(spec, points, store, each_row)
        else:
            with StudyEngine(address or None, workers) as own:
                result = own.run(spec, points, store, each_row)
    store.finish([p.case_id for p in points])
    return store, result


def main(argv: Sequence[str] | None = None) -> int:
    """The command (see the module); returns the exit code."""
    args = parser().parse_args(argv)
    try:
        spec = spec_from_args(args)
        points = points_from_args(args)
    except (SurfaceError, ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    out = Path(args.out or f"results/study-{args.robot}")
    try:
        store, result = run_study(spec, points, out, address=args.address, workers=args.workers)
    except StoreError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    rows = store.rows()
    info = summary(rows, spec.criteria)
    name = f"study_{args.robot}"
    written = write_maps(rows, spec.criteria, out, name) + write_summary(info, out)
    if args.docs:
        docs = Path(args.docs)
        write_maps(rows, spec.criteria, docs, name)
        write_summary(info, docs)
    print(f"{len(rows)}/{len(points)} cases in {store.path} ({result.computed} computed now, "
          f"{result.rate:.2f} cases/s); {', '.join(str(p) for p in written)}")  # fmt: skip
    if result.failed:
        for case, error in sorted(result.failed.items()):
            print(f"failed: {case}: {error}", file=sys.stderr)
        return EXIT_FAILED
    return 0


if __name__ == "__main__":
    sys.exit(main())
