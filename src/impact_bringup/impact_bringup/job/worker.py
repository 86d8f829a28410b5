"""The job's work that needs no simulator, done in a process of its own while impacts run.

Two pieces of each impact's work depend on nothing the job waits for:

- ``prediction``: the linear prediction (:meth:`ImpactPredictor.path_prediction`: the model
  linearised at every period over the job's window, and the error budget) depends on the
  configuration and the gains only: submitted before the impact starts, taken after it is
  recorded;
- ``scene``: the recording's 3-D scene of the window (:func:`window_scene`: /tf_static, /tf
  and the MarkerArrays, every 2 ms of sim time) depends on the recorded states only: submitted
  once the impact is recorded, written while the next impact runs.

A second worker draws each experiment's figures (``figures``) once it has run
(:mod:`impact_bringup.job.rendering`).

Together about 80 ms of CPU per impact (``docs/performance.md``), which the job
used to spend after each impact while the simulator and the controller idled. One worker
process builds the same :class:`ImpactPredictor` and arm from the job's :class:`JobConfig`;
Pinocchio and rclpy's serialisation hold the GIL, so a thread would slow the job's recorder
instead. The worker is ``python -m impact_bringup.job.worker``, fed pickled requests on its
stdin and answering on its stdout, in order (not ``multiprocessing``, whose children import the
parent's ``__main__`` again: a user's script without a main guard would run twice).

Every answer is the same as the one computed in the job's process (the same code and inputs;
checked by ``test/test_job_worker.py``). A worker that fails to start or dies is
replaced by the job's own process for the rest of the run, with one warning: a lost worker
never costs a prediction or a scene. An exception raised by the work itself is raised again
in the job, as it would be there.
"""

from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
import threading
from collections import deque
from concurrent.futures import Future
from typing import Any, BinaryIO

import numpy as np

from impact_bringup.prediction import ImpactPredictor
from impact_dynamics import ArmModel

#: The kinds of work (:meth:`JobWorker.submit`'s first argument).
KINDS = ("prediction", "scene", "figures")


def _do(predictor: ImpactPredictor, kind: str, args: tuple) -> Any:
    """One piece of work, in the worker or (the worker lost) in the job."""
    if kind == "prediction":
        q, h1, h2, *other = args  # another gate and approach speed than the job's, if given
        gate, speed = (*other, None, None)[:2]
        return predictor.path_prediction(np.asarray(q, dtype=float), h1, h2, gate, speed)
    if kind == "scene":
        from impact_bringup.job.scene_recording import raw_window_scene

        return raw_window_scene(*args, predictor.arm)
    if kind == "figures":  # a worker of its own (impact_bringup.job.rendering)
        from impact_bringup.job.figures import render_experiment

        return [str(p) for p in render_experiment(predictor.arm, *args)]
    raise ValueError(f"unknown kind of work {kind!r} (known: {', '.join(KINDS)})")


class WorkerLost(RuntimeError):
    """The worker process ended, or its pipe broke, before it answered."""


class JobWorker:
    """The job's predictions and scenes beside the impacts (see the module docstring).

    Args:
        predictor: the job's own predictor (its arm, normal and config are the worker's too;
            it answers in this process when the worker is lost, or with ``in_process``).
        in_process: do all the work here, at :meth:`submit` (no worker).

    Attributes:
        lost: why the worker was lost (None while it serves, or with ``in_process``).
    """

    def __init__(self, predictor: ImpactPredictor, *, in_process: bool = False) -> None:
        self._predictor = predictor
        self._process: subprocess.Popen[bytes] | None = None
        self._pending: deque[Future[Any]] = deque()
        self._lock = threading.Lock()
        self._closing = False
        self._reader: threading.Thread | None = None
        self.lost: str | None = None
        if in_process:
            return
        try:
            self._process = subprocess.Popen(
                [sys.executable, "-m", "impact_bringup.job.worker"],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                env=os.environ.copy(),
            )
            _send(self._process.stdin, setup_message(predictor))
        except OSError as exc:  # no process to be had: this one does it
            self._lose(exc)
            return
        self._reader = threading.Thread(
            target=self._read, args=(self._process,), name="prediction_worker", daemon=True
        )
        self._reader.start()

    @property
    def in_worker(self) -> bool:
        """True while predictions go to the worker process."""
        return self._process is not None and self.lost is None and not self._closing

    @property
    def pid(self) -> int | None:
        """The worker's process id (None without one)."""
        return self._process.pid if self._process is not None else None

    def _lose(self, exc: BaseException) -> None:
        with self._lock:
            if self.lost is not None:
                return
            self.lost = f"{type(exc).__name__}: {exc}"
            pending, self._pending = list(self._pending), deque()
        print(
            f"warning: the job's worker process is lost ({self.lost}); the job computes the "
            "linear predictions and the scenes itself from here on",
            file=sys.stderr,
            flush=True,
        )
        for future in pending:
            future.set_exception(WorkerLost(self.lost))

    def _read(self, process: subprocess.Popen[bytes]) -> None:
        """The answers, in the order asked (the worker's stdout)."""
        assert process.stdout is not None
        try:
            while True:
                ok, value = pickle.load(process.stdout)
                with self._lock:
                    future = self._pending.popleft()
                if ok:
                    future.set_result(value)
                else:
                    future.set_exception(value)
        except Exception as exc:  # EOF, a broken pipe: the worker is gone
            if self._closing:
                return
            code = process.poll()
            self._lose(WorkerLost(f"worker ended (exit {code})") if code is not None else exc)

    def submit(self, kind: str, *args: Any) -> Future[Any]:
        """Start a piece of work (:data:`KINDS`): ``("prediction", q, h1, h2, activation)``
        (activation None: the job's), ``("scene", raw, start_ns, end_ns)``
        (:func:`~impact_bringup.job.scene_recording.raw_window`) or ``("figures", name, runs,
        out, wall_point, wall_normal)`` (:func:`~impact_bringup.job.rendering.
        render_experiment`); :meth:`result` takes it."""
        if kind not in KINDS:
            raise ValueError(f"unknown kind of work {kind!r} (known: {', '.join(KINDS)})")
        if kind == "prediction":
            q, h1, h2, *other = args
            gate, speed = (*other, None, None)[:2]
            args = ([float(v) for v in q], float(h1), float(h2), gate, speed)
        future: Future[Any] = Future()
        future.work = (kind, args)  # type: ignore[attr-defined]
        if self.in_worker:
            try:
                with self._lock:
                    self._pending.append(future)
                    _send(self._process.stdin, (kind, args))
                return future
            except OSError as exc:
                self._lose(exc)
        if not future.done():
            future.set_result(_do(self._predictor, kind, args))
        return future

    def result(self, future: Future[Any]) -> Any:
        """The answer ``future`` stands for (computed here if the worker was lost)."""
        try:
            return future.result()
        except WorkerLost:
            return _do(self._predictor, *future.work)  # type: ignore[attr-defined]

    def close(self) -> None:
        """Stop the worker (predictions not taken are dropped)."""
        process, self._process = self._process, None
        if process is None:
            return
        self._closing = True
        try:
            process.stdin.close()
            process.wait(timeout=5.0)
        except (OSError, subprocess.TimeoutExpired):
            process.kill()
            process.wait()
        if self._reader is not None:
            self._reader.join(timeout=5.0)
        if process.stdout is not None:
            process.stdout.close()


def _send(stream: BinaryIO | None, value: object) -> None:
    assert stream is not None
    pickle.dump(value, stream, protocol=pickle.HIGHEST_PROTOCOL)
    stream.flush()


def setup_message(predictor: ImpactPredictor) -> tuple:
    """The worker's first request: how to build the same predictor there (the arm's URDF, tip
    frame and task axes, the wall normal, the impact's conditions, the window)."""
    arm = predictor.arm
    recipe = (str(arm.urdf_path), arm.model.frames[arm.tip_frame_id].name, arm.task_axes)
    return recipe, np.asarray(predictor.normal, float), predictor.base, predictor.window


def serve(requests: BinaryIO, answers: BinaryIO) -> None:
    """The worker: the job's predictor from the first request (:func:`setup_message`), then
    one answer per (kind, args) until the input ends."""
    (urdf, tip_frame, axes), normal, conditions, window = pickle.load(requests)
    arm = ArmModel(urdf, tip_frame=tip_frame, task_axes=axes, gravity=conditions.gravity)
    predictor = ImpactPredictor(arm, normal, conditions, window)
    while True:
        try:
            kind, args = pickle.load(requests)
        except EOFError:
            return
        try:
            answer: tuple[bool, object] = (True, _do(predictor, kind, args))
        except Exception as exc:  # raised again in the job, as it would be there
            answer = (False, exc)
        _send(answers, answer)


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the job's to handle
    serve(sys.stdin.buffer, sys.stdout.buffer)
