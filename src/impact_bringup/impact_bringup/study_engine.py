"""A study's cases on Dask distributed: a local cluster by default, a running one by address.

:class:`StudyEngine` is a Dask ``Client``: of a ``LocalCluster`` it starts on this machine
(``workers`` processes, one thread each, each under a nanny that restarts it if it dies), or of
the scheduler at ``address`` (workers started by hand, ``dask scheduler`` / ``dask worker``, in
the suite's environment). :meth:`StudyEngine.run` submits one task per unfinished case
(:func:`impact_bringup.study_case.run_case`, the same function everywhere) and hands each row
to the :class:`~impact_bringup.study_store.ResultStore` as it arrives. A worker killed
mid-study loses nothing: the scheduler runs its cases again elsewhere; a result that arrives
twice is written once (the store's ids). Why Dask and not Ray: docs/study.md.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from impact_bringup.study_case import StudySpec, run_case
from impact_bringup.study_store import ResultStore
from impact_bringup.study_surface import StudyPoint


@dataclass
class StudyRun:
    """What one run of a study did.

    Attributes:
        computed: cases run by this run; written: rows it added to the store (fewer when a
            result came twice); failed: case id → error of a task that raised (not written:
            a rerun tries them again); seconds: wall time of the run [s].
    """

    computed: int = 0
    written: int = 0
    failed: dict[str, str] | None = None
    seconds: float = 0.0

    @property
    def rate(self) -> float:
        """Cases per second of this run."""
        return self.computed / self.seconds if self.seconds > 0 else 0.0


class StudyEngine:
    """A Dask client for studies (a context manager: the local cluster stops on exit).

    Args:
        address: a running scheduler (``tcp://host:8786``); None: a local cluster.
        workers: the local cluster's worker processes (None: this machine's cores).
    """

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        from dask.distributed import Client, LocalCluster

        self.cluster = None
        if address:
            self.client = Client(address, timeout="20s")
        else:
            self.cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            self.client = Client(self.cluster)

    def __enter__(self) -> StudyEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect, and stop the local cluster if this engine started it."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def worker_pids(self) -> list[int]:
        """The process ids of the workers (not of their nannies)."""
        return sorted(self.client.run(os.getpid).values())

    def run(
        self,
        spec: StudySpec,
        points: Sequence[StudyPoint],
        store: ResultStore,
        on_row: Callable[[int, int], None] | None = None,
    ) -> StudyRun:
        """Run the cases of ``points`` that ``store`` does not have; write each row as it
        arrives. ``on_row(done, total)`` is called after each (the progress bar)."""
        from dask.distributed import as_completed

        start = time.perf_counter()
        todo = [p for p in points if p.case_id not in store.done]
        result = StudyRun(failed={})
        if not todo:
            return result
        futures = {
            self.client.submit(run_case, spec, p, key=f"impact-case-{spec.key()}-{p.case_id}"): p
            for p in todo
        }
        done = len(points) - len(todo)
        for future in as_completed(futures):
            point = futures.pop(future)
            try:
                row: dict[str, Any] = future.result()
            except Exception as exc:  # a bug in a case: reported, not written, retried next run
                result.failed[point.case_id] = f"{type(exc).__name__}: {exc}"
                continue
            finally:
                future.release()  # the result is on disk: no worker needs to keep it
            result.computed += 1
            result.written += store.add(row)
            done += 1
            if on_row is not None:
                on_row(done, len(points))
        result.seconds = time.perf_counter() - start
        return result
