"""The job's linear predictions in a worker process (issue 25): the same answer as in the job's
own process, bit for bit, and a lost worker costs no prediction."""

from __future__ import annotations

import io
import math
import os
import pickle
import signal

import numpy as np
import pytest

from impact_bringup.job_config import JobConfig
from impact_bringup.prediction import ImpactPredictor, with_causes
from impact_bringup.prediction_worker import PredictionWorker, serve
from impact_dynamics import unit_direction
from impact_dynamics.model.robots import load_robot


def _predictor(robot: str) -> ImpactPredictor:
    config = JobConfig.for_robot(robot)
    arm = load_robot(robot).arm
    normal = unit_direction(np.asarray(config.wall_normal, dtype=float), arm.m)
    return ImpactPredictor(arm, normal, config)


@pytest.mark.parametrize("robot", ["paper_3r", "panda"])
def test_the_worker_answers_as_the_job_process_does(robot: str) -> None:
    predictor = _predictor(robot)
    q = np.asarray(predictor.config.test_q, dtype=float)
    cases = [(q, 1.0, 1.0), (q, 5.0, 0.5), (q + 0.05, 2.0, 1.0)]
    worker = PredictionWorker(predictor)
    try:
        assert worker.in_worker
        futures = [worker.submit(*case) for case in cases]  # all at once: answered in order
        answers = [worker.result(f) for f in futures]
    finally:
        worker.close()
    assert worker.lost is None
    for case, (predicted, budget) in zip(cases, answers, strict=True):
        expected, expected_budget = predictor.path_prediction(*case)
        assert predicted == expected  # every field, bit for bit
        assert budget == expected_budget
        assert math.isfinite(predicted["peak_penetration"]) and predicted["peak_penetration"] > 0
        # the job's causes from it equal the in-process linear_prediction's
        assert with_causes((predicted, budget), 1e-3) == predictor.linear_prediction(*case, 1e-3)


def test_a_refused_configuration_is_an_error_answer_not_an_exception() -> None:
    predictor = _predictor("paper_3r")
    singular = np.zeros(3)  # stretched out: the task mass is singular
    worker = PredictionWorker(predictor)
    try:
        answer = worker.result(worker.submit(singular, 1.0, 1.0))
    finally:
        worker.close()
    assert answer == predictor.path_prediction(singular, 1.0, 1.0)
    assert "error" in answer[0] and answer[1] is None
    assert with_causes(answer, 1e-3) == (answer[0], {})


def test_a_killed_worker_costs_no_prediction(capfd) -> None:
    predictor = _predictor("paper_3r")
    q = np.asarray(predictor.config.test_q, dtype=float)
    worker = PredictionWorker(predictor)
    try:
        first = worker.result(worker.submit(q, 1.0, 1.0))  # the worker is up
        os.kill(worker.pid, signal.SIGKILL)
        answers = [worker.result(worker.submit(q, h1, 1.0)) for h1 in (1.0, 3.0)]
    finally:
        worker.close()
    assert worker.lost is not None and not worker.in_worker
    assert "the prediction worker is lost" in capfd.readouterr().err
    assert answers[0] == first
    assert answers[1] == predictor.path_prediction(q, 3.0, 1.0)


def test_the_worker_answers_an_exception_with_the_exception() -> None:
    """serve() itself (the worker's loop) on in-memory streams: a request it cannot take is
    answered with its exception (raised again in the job) and the next one is served."""
    predictor = _predictor("paper_3r")
    q = list(predictor.config.test_q)
    requests = io.BytesIO()
    for value in ((predictor.config, predictor.normal), (["x", 1, 2], 1.0, 1.0), (q, 1.0, 1.0)):
        pickle.dump(value, requests)
    requests.seek(0)
    answers = io.BytesIO()
    serve(requests, answers)  # returns at the end of its input
    answers.seek(0)
    (ok_bad, bad), (ok_good, good) = pickle.load(answers), pickle.load(answers)
    assert not ok_bad and isinstance(bad, ValueError)
    assert ok_good and good == predictor.path_prediction(np.asarray(q), 1.0, 1.0)


def test_in_process_needs_no_worker() -> None:
    predictor = _predictor("paper_3r")
    q = np.asarray(predictor.config.test_q, dtype=float)
    worker = PredictionWorker(predictor, in_process=True)
    future = worker.submit(q, 1.0, 1.0)
    assert not worker.in_worker and future.done() and worker.pid is None
    assert worker.result(future) == predictor.path_prediction(q, 1.0, 1.0)
    worker.close()
