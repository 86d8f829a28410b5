"""A study's cases on Dask distributed: a local cluster by default, a running one by address.

:class:`StudyEngine` is a Dask ``Client``: of a ``LocalCluster`` it starts on this machine
(``workers`` processes, one thread each, each under a nanny that restarts it if it dies), or of
the scheduler at ``address`` (workers started by hand, ``dask scheduler`` / ``dask worker``, in
the suite's environment; ``tls://`` with a ``Security``, :mod:`impact_bringup.study.cluster`).
:meth:`StudyEngine.run` submits one task per unfinished case
(:func:`impact_bringup.study.case.run_case`, the same function everywhere) and hands each row
to the :class:`~impact_bringup.study.store.ResultStore` as it arrives. A worker killed
mid-study loses nothing: the scheduler runs its cases again elsewhere; a result that arrives
twice is written once (the store's ids). A cluster that goes away (the scheduler lost, or no
worker for ``worker_timeout`` seconds) ends the run with :attr:`StudyRun.lost` saying what
happened, the rows written so far kept; Dask's own log of the loss is kept quiet. Why Dask and
not Ray: docs/study.md.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from impact_bringup.study.case import StudySpec, run_case
from impact_bringup.study.store import ResultStore
from impact_bringup.study.surface import StudyPoint

#: the reason the engine cancels the cases with when the worker pool is gone
POOL_LOST = "worker-pool-lost"


class ClusterError(RuntimeError):
    """The cluster could not be reached (the scheduler's address, its TLS)."""


@contextlib.contextmanager
def _dask_quiet() -> Iterator[None]:
    """Dask's loggers silent for the block (its tracebacks of a connection it lost): each
    ``distributed.*`` logger (Dask's config gives several a level of their own)."""
    names = [n for n in logging.root.manager.loggerDict if n.split(".")[0] == "distributed"]
    logs = [logging.getLogger(n) for n in ["distributed", *names]]
    levels = [log.level for log in logs]
    for log in logs:
        log.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for log, level in zip(logs, levels, strict=True):
            log.setLevel(level)


@dataclass
class StudyRun:
    """What one run of a study did.

    Attributes:
        computed: cases run by this run; written: rows it added to the store (fewer when a
            result came twice); failed: case id → error of a task that raised (not written:
            a rerun tries them again); seconds: wall time of the run [s]; lost: what happened
            to a cluster that went away mid-run ("" when it did not; the unfinished cases are
            neither failed nor written: a rerun runs them).
    """

    computed: int = 0
    written: int = 0
    failed: dict[str, str] | None = None
    seconds: float = 0.0
    lost: str = ""

    @property
    def rate(self) -> float:
        """Cases per second of this run."""
        return self.computed / self.seconds if self.seconds > 0 else 0.0


class StudyEngine:
    """A Dask client for studies (a context manager: the local cluster stops on exit).

    Args:
        address: a running scheduler (``tcp://host:8786``, ``tls://host:8786``); None: a local
            cluster.
        workers: the local cluster's worker processes (None: this machine's cores).
        security: a ``distributed.security.Security`` for a ``tls://`` address
            (:func:`impact_bringup.study.cluster.tls_security`).
        worker_timeout: seconds without a single worker after which a run gives up [s].

    Raises:
        ClusterError: the scheduler at ``address`` cannot be reached within 20 s.
    """

    def __init__(
        self,
        address: str | None = None,
        workers: int | None = None,
        *,
        security: Any = None,
        worker_timeout: float = 60.0,
    ) -> None:
        from dask.distributed import Client, LocalCluster

        if not worker_timeout > 0:
            raise ValueError(f"worker_timeout must be > 0 s, got {worker_timeout!r}")
        self.cluster = None
        self.worker_timeout = float(worker_timeout)
        self._lost = False
        if address:
            self.address = address
            try:
                with _dask_quiet():
                    self.client = Client(address, timeout="20s", security=security)
            except (OSError, TimeoutError, ValueError) as exc:
                reason = " ".join(str(exc).split())  # one line
                message = f"cannot reach the Dask scheduler at {address}: {reason}"
                raise ClusterError(message) from None
        else:
            self.cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            self.client = Client(self.cluster)
            self.address = self.cluster.scheduler_address

    def __enter__(self) -> StudyEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect, and stop the local cluster if this engine started it (quietly after a
        lost cluster: Dask would log its failed reconnection)."""
        with _dask_quiet() if self._lost else contextlib.nullcontext():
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
        arrives. ``on_row(done, total)`` is called after each (the progress bar). A cluster
        that goes away ends the run early with :attr:`StudyRun.lost` set."""
        from dask.distributed import as_completed
        from distributed.client import FutureCancelledError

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
        stop = threading.Event()
        watchdog = threading.Thread(target=self._watch_pool, args=(futures, stop), daemon=True)
        watchdog.start()
        try:
            for future in as_completed(futures):
                point = futures.pop(future)
                try:
                    row: dict[str, Any] = future.result()
                except FutureCancelledError as exc:  # the cluster went away: nothing ran it
                    result.lost = self._lost_reason(exc.reason)
                    break
                except Exception as exc:  # a bug in a case: reported, not written, retried
                    result.failed[point.case_id] = f"{type(exc).__name__}: {exc}"
                    continue
                finally:
                    future.release()  # the result is on disk: no worker needs to keep it
                result.computed += 1
                result.written += store.add(row)
                done += 1
                if on_row is not None:
                    on_row(done, len(points))
        finally:
            stop.set()  # a watchdog still waiting on a scheduler that is gone ends with it
            watchdog.join(timeout=2.0)
        self._lost = bool(result.lost)
        result.seconds = time.perf_counter() - start
        return result

    def _lost_reason(self, reason: str) -> str:
        """What happened, from the reason Dask (or the watchdog) cancelled a case with."""
        if reason == POOL_LOST:
            return f"no Dask worker at {self.address} for {self.worker_timeout:g} s"
        if reason == "scheduler-connection-lost":
            return f"lost the connection to the Dask scheduler at {self.address}"
        return f"the Dask scheduler at {self.address} cancelled the cases ({reason})"

    def _watch_pool(self, futures: dict[Any, StudyPoint], stop: threading.Event) -> None:
        """Until ``stop``: cancel the pending cases once the cluster has had no worker for
        :attr:`worker_timeout` seconds (Dask would wait for one for ever)."""
        period = min(1.0, self.worker_timeout / 4.0)
        last_seen = time.monotonic()
        while not stop.wait(period):
            if self.client.status != "running":
                return  # the scheduler is gone: the cancelled cases tell the run
            try:
                workers = len(self.client.nthreads())
            except Exception:  # lost while asking
                return
            now = time.monotonic()
            if workers:
                last_seen = now
            elif now - last_seen >= self.worker_timeout:
                self.client.cancel(list(futures.copy()), reason=POOL_LOST, msg="no worker left")
                return
