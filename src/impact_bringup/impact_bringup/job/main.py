"""The main job: start the suite, plan, run impacts, record them, reproduce the paper's figures.

``python -m impact_bringup.job`` (``make run``) or ``ros2 run impact_bringup impact_experiments``.
Simulator, controller and planner run as separate processes; the simulator in lockstep, so the
results are deterministic and do not depend on machine load. Each run writes a new folder
``<output>/<UTC time>/`` with ``recording.mcap`` (with ``/robot_description`` and the 3-D scene
on ``/impact_sim/markers``), ``csv/<impact>.csv``, ``figures/*.png``, the Fig. 4 impacts as
``figures/fig4_impacts.gif``, ``summary.json`` and the nodes' logs; a folder whose run did not
finish keeps an ``INCOMPLETE`` file and ``"complete": false`` in ``summary.json``. The committed
copies in ``docs/`` change only with ``--docs`` (``make docs``), never with ``make run``.

The job is ``options → run → outcome → report``: :mod:`.cli` parses the options into a
:class:`~.config.JobConfig`, :func:`.run.run_job` runs it into a :class:`~.run.JobOutcome`,
:func:`.report.report` writes and prints that.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from impact_bringup.job.cli import EXIT_USAGE, config_from_args, parse_args
from impact_bringup.job.report import report
from impact_bringup.job.run import new_run_dir, run_job, unreachable_wall


def main(argv: Sequence[str] | None = None) -> int:
    """Run the main job; exit code 0 on success, 1 on failure, 130 on Ctrl-C, 2 for bad options."""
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
    outcome = run_job(
        config, run_dir, graph_only_check=args.graph_only, separate=args.processes == "separate"
    )
    if args.graph_only:
        return outcome.code
    return report(outcome, args.docs)


if __name__ == "__main__":
    sys.exit(main())
