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

from impact_bringup.job.impact_run import ImpactRun
from impact_dynamics import ArmModel

#: An experiment's figures as drawn: (how many runs they show, the files).
Rendered = dict[str, tuple[int, list[Path]]]


def render_experiment(
    arm: ArmModel | None,
    name: str,
    runs: Sequence[ImpactRun],
    out: Path,
    wall_point: Sequence[float],
    wall_normal: Sequence[float],
) -> list[Path]:
    """Draw the figures of experiment ``name`` from its ``runs`` into ``out`` (Fig. 4 also
    its GIF, for which ``arm`` is the job's arm); the files written."""
    from impact_bringup.job.animation import FIG4_GIF, write_impact_animation
    from impact_bringup.job.figures import experiment_figures

    paths = experiment_figures(name, runs, Path(out))
    if name == "fig4" and runs:
        gif = write_impact_animation(runs, wall_point, wall_normal, Path(out) / FIG4_GIF, arm=arm)
        paths += [gif] if gif is not None else []
    return paths


class FigureRenders:
    """Figures drawn in a worker of their own while the report draws the others (the module
    docstring).

    Args:
        predictor: the job's predictor (the worker builds the same arm from it).
        wall_point, wall_normal: the job's wall (the GIF draws it).
        out: the run's ``figures/`` folder.
        in_process: draw here, at :meth:`submit` (no worker).
    """

    def __init__(
        self,
        predictor: Any,
        wall_point: Sequence[float],
        wall_normal: Sequence[float],
        out: Path,
        *,
        in_process: bool = False,
    ) -> None:
        from impact_bringup.job.figures import FIGURE_EXPERIMENTS
        from impact_bringup.job.worker import JobWorker

        self._experiments = FIGURE_EXPERIMENTS
        self._wall = ([float(v) for v in wall_point], [float(v) for v in wall_normal])
        self._out = Path(out)
        self._worker = JobWorker(predictor, in_process=in_process)
        self._pending: list[tuple[str, int, Future[Any]]] = []
        if self._worker.in_worker:  # its imports now, while the nodes start: nothing drawn
            self._warm = self._worker.submit("figures", "fig4", [], str(self._out), *self._wall)

    def start(self, results: dict[str, list[ImpactRun]]) -> None:
        """Start drawing the figures of ``results`` that go to the worker: Fig. 4's."""
        self.submit("fig4", results.get("fig4") or [])

    def submit(self, name: str, runs: Sequence[ImpactRun]) -> None:
        """Start drawing experiment ``name``'s figures from its ``runs`` (nothing for an
        experiment without figures or runs)."""
        if name not in self._experiments or not runs:
            return
        future = self._worker.submit("figures", name, list(runs), str(self._out), *self._wall)
        self._pending.append((name, len(runs), future))

    def submitted(self) -> dict[str, int]:
        """The experiments given to the worker, and how many runs each."""
        return {name: count for name, count, _ in self._pending}

    def collect(self, wait: bool = True) -> Rendered:
        """The figures drawn, by experiment (``wait``: also those still being drawn; else only
        those done). One whose drawing raised is left out: the report draws it again."""
        rendered: Rendered = {}
        for name, count, future in self._pending:
            if not (wait or future.done()):
                continue
            try:
                paths = self._worker.result(future)
            except Exception:  # drawn again by the report, where its error shows
                continue
            rendered[name] = (count, [Path(p) for p in paths])
        return rendered

    def close(self) -> None:
        """Stop the worker (figures not collected are dropped)."""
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
    from impact_bringup.job.figures import FIGURE_EXPERIMENTS, budget_figure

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
