"""The job's figures, drawn on both cores after the last impact.

Drawing the figures (matplotlib: the PNGs of Figs. 4–8, the error budget and the Fig. 4 GIF)
took about 3 s of one core after the last impact, while the other core idled. Fig. 4's (its GIF
about 1.3 s of them) depend on Fig. 4's runs only: :class:`FigureRenders` gives them to the
job's worker (:class:`~impact_bringup.job.worker.JobWorker`, idle once the last impact's
prediction and scene are taken; it imports matplotlib at the job's start, while the nodes
start), and the report draws the others meanwhile (:func:`report_figures`). (Drawing each
experiment's figures while the next ones ran was tried: the impacts use both cores, and the job
took as long. A worker process of the figures' own cost every job its start-up, about 1.5 s of
CPU.) A figure whose drawing failed, or an interrupted job's, is drawn by the report in the
job's process, as every figure was before; either way the same code draws it from the same runs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import Future
from pathlib import Path
from typing import Any

from impact_bringup.job.figures import FIGURE_EXPERIMENTS, budget_figure, render_experiment
from impact_bringup.job.impact_run import ImpactRun
from impact_bringup.job.worker import JobWorker
from impact_dynamics import ArmModel

#: An experiment's figures as drawn: (how many runs they show, the files).
Rendered = dict[str, tuple[int, list[Path]]]


#: The experiments whose figures the worker draws: Fig. 4's (its GIF, about 1.3 s, is the
#: longest to draw; the report's share is about as long).
IN_WORKER = ("fig4",)


class FigureRenders:
    """Figures drawn in the job's worker while the report draws the others (the module
    docstring). The worker is closed by :meth:`close` once figures were given to it (by the
    runner otherwise: :attr:`started`).

    Args:
        worker: the job's worker.
        wall_point, wall_normal: the job's wall (the GIF draws it).
        out: the run's ``figures/`` folder.
        experiments: the experiments the job runs; with one of :data:`IN_WORKER` the worker
            imports what drawing needs now.
    """

    def __init__(
        self,
        worker: JobWorker,
        wall_point: Sequence[float],
        wall_normal: Sequence[float],
        out: Path,
        experiments: Sequence[str] = IN_WORKER,
    ) -> None:
        self._wall = ([float(v) for v in wall_point], [float(v) for v in wall_normal])
        self._out = Path(out)
        self._pending: list[tuple[str, int, Future[Any]]] = []
        self._worker = worker
        if worker.in_worker and set(experiments) & set(IN_WORKER):
            # its imports now, while the nodes start (nothing is drawn)
            worker.submit("figures", IN_WORKER[0], [], str(self._out), *self._wall)

    @property
    def started(self) -> bool:
        """True once figures were given to the worker (then :meth:`close` closes it)."""
        return bool(self._pending)

    def start(self, results: dict[str, list[ImpactRun]]) -> None:
        """Start drawing the figures of ``results`` that go to the worker (:data:`IN_WORKER`;
        nothing without a worker or without runs)."""
        for name in IN_WORKER:
            runs = results.get(name) or []
            if not (self._worker.in_worker and runs):
                continue
            future = self._worker.submit("figures", name, list(runs), str(self._out), *self._wall)
            self._pending.append((name, len(runs), future))

    def submitted(self) -> dict[str, int]:
        """The experiments given to the worker, and how many runs each."""
        return {name: count for name, count, _ in self._pending}

    def collect(self) -> Rendered:
        """The figures the worker drew, by experiment, waiting for those being drawn. One
        whose drawing raised is left out: the report draws it again."""
        rendered: Rendered = {}
        for name, count, future in self._pending:
            try:
                paths = self._worker.result(future)
            except Exception:  # drawn again by the report, where its error shows
                continue
            rendered[name] = (count, [Path(p) for p in paths])
        return rendered

    def close(self) -> None:
        """Stop the worker, when figures were given to it (figures not collected are
        dropped)."""
        if self.started:
            self._worker.close()


def report_figures(
    results: dict[str, list[ImpactRun]],
    renders: FigureRenders | None,
    arm: Callable[[], ArmModel],
    wall_point: Sequence[float],
    wall_normal: Sequence[float],
    out: Path,
) -> list[Path]:
    """Every figure of ``results`` in ``out``: those ``renders`` was given drawn there (for
    the same runs), the others drawn here meanwhile, then the error budget; the PNGs first, in
    the order of :data:`~impact_bringup.job.figures.FIGURE_EXPERIMENTS`, then the GIF.
    ``renders`` (None: every figure here) is closed.

    ``arm``: gives the job's arm (called only when Fig. 4 is drawn here)."""

    def here(name: str) -> list[Path]:
        runs = results.get(name) or []
        chain = arm() if name == "fig4" and runs else None
        return render_experiment(chain, name, runs, out, wall_point, wall_normal)

    submitted = renders.submitted() if renders is not None else {}
    drawn = {
        name: here(name)
        for name in FIGURE_EXPERIMENTS
        if submitted.get(name) != len(results.get(name) or [])
    }
    budget = budget_figure(results, out) if results else []
    try:
        for name, (count, paths) in (renders.collect() if renders else {}).items():
            if name not in drawn and count == len(results.get(name) or []):
                drawn[name] = paths
    finally:
        if renders is not None:
            renders.close()
    for name in FIGURE_EXPERIMENTS:  # one the worker did not draw: drawn here after all
        if name not in drawn:
            drawn[name] = here(name)
    paths = [p for name in FIGURE_EXPERIMENTS for p in drawn[name]] + budget
    return [p for p in paths if p.suffix != ".gif"] + [p for p in paths if p.suffix == ".gif"]
