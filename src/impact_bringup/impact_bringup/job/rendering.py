"""The job's figures, drawn on both cores after the last impact.

Drawing the figures (matplotlib: the PNGs of Figs. 4–8, the error budget and the Fig. 4 GIF)
took about 3 s of one core after the last impact, while the other core idled. Fig. 4's (its GIF
about 1.3 s of them) depend on Fig. 4's runs only: :class:`FigureRenders` sends them to a
:class:`~impact_bringup.job.worker.JobWorker` of its own, started with the job (its imports
done while the nodes start), and the report draws the others meanwhile (:func:`report_figures`).
(Drawing each experiment's figures while the next ones run was tried: the impacts use both
cores, and the job took as long.) A figure whose drawing failed, or an interrupted job's, is
drawn by the report in the job's process, as every figure was before; either way the same code
draws it from the same runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import Future
from pathlib import Path
from typing import Any

from impact_bringup.job.figures import FIGURE_EXPERIMENTS, budget_figure, render_experiment
from impact_bringup.job.impact_run import ImpactRun
from impact_bringup.job.worker import JobWorker

#: An experiment's figures as drawn: (how many runs they show, the files).
Rendered = dict[str, tuple[int, list[Path]]]


#: The experiments whose figures the worker draws: Fig. 4's (its GIF, about 1.3 s, is the
#: longest to draw; the report's share is about as long).
IN_WORKER = ("fig4",)


class FigureRenders:
    """Figures drawn in a worker of their own while the report draws the others (the module
    docstring).

    Args:
        predictor: the job's predictor (the worker builds the same arm from it).
        wall_point, wall_normal: the job's wall (the GIF draws it).
        out: the run's ``figures/`` folder.
        experiments: the experiments the job runs; without one of :data:`IN_WORKER` no worker
            is started (a process's CPU for nothing to draw).
        in_process: draw here, at :meth:`start` (no worker).
    """

    def __init__(
        self,
        predictor: Any,
        wall_point: Sequence[float],
        wall_normal: Sequence[float],
        out: Path,
        experiments: Sequence[str] = IN_WORKER,
        *,
        in_process: bool = False,
    ) -> None:
        self._wall = ([float(v) for v in wall_point], [float(v) for v in wall_normal])
        self._out = Path(out)
        self._pending: list[tuple[str, int, Future[Any]]] = []
        self._worker: JobWorker | None = None
        if set(experiments) & set(IN_WORKER):
            self._worker = JobWorker(predictor, in_process=in_process)
        if self._worker is not None and self._worker.in_worker:
            # its imports now, while the nodes start (nothing is drawn)
            self._worker.submit("figures", IN_WORKER[0], [], str(self._out), *self._wall)

    def start(self, results: dict[str, list[ImpactRun]]) -> None:
        """Start drawing the figures of ``results`` that go to the worker (:data:`IN_WORKER`;
        nothing without a worker or without runs)."""
        for name in IN_WORKER:
            runs = results.get(name) or []
            if self._worker is None or not runs:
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
                paths = self._worker.result(future)  # type: ignore[union-attr]
            except Exception:  # drawn again by the report, where its error shows
                continue
            rendered[name] = (count, [Path(p) for p in paths])
        return rendered

    def close(self) -> None:
        """Stop the worker (figures not collected are dropped)."""
        if self._worker is not None:
            self._worker.close()


def report_figures(
    results: dict[str, list[ImpactRun]],
    renders: FigureRenders | None,
    arm: Any,
    wall_point: Sequence[float],
    wall_normal: Sequence[float],
    out: Path,
) -> list[Path]:
    """Every figure of ``results`` in ``out``: those ``renders`` was given drawn there (for
    the same runs), the others drawn here meanwhile, then the error budget; the PNGs first, in
    the order of :data:`~impact_bringup.job.figures.FIGURE_EXPERIMENTS`, then the GIF.
    ``renders`` (None: every figure here) is closed.

    ``arm``: a callable giving the job's arm (called only when Fig. 4 is drawn here)."""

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
