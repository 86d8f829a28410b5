"""The job's worker process (issue 25): the same linear predictions and 3-D scenes as the job's
own process, bit for bit; a lost worker costs no prediction and no scene."""

from __future__ import annotations

import io
import math
import os
import pickle
import signal

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from impact_bringup.graph.client import ImpactWindow, RecordedMessage
from impact_bringup.job import rendering
from impact_bringup.job.config import JobConfig
from impact_bringup.job.figures import render_experiment
from impact_bringup.job.impact_run import ImpactRun
from impact_bringup.job.rendering import FigureRenders, report_figures
from impact_bringup.job.scene_recording import raw_window, window_scene
from impact_bringup.job.worker import JobWorker, serve, setup_message
from impact_bringup.metrics import ImpactMetrics
from impact_bringup.prediction import ImpactPredictor, with_causes
from impact_dynamics import unit_direction
from impact_dynamics.model.robots import load_robot
from impact_interfaces.msg import ContactState
from tf2_msgs.msg import TFMessage


def _predictor(robot: str) -> ImpactPredictor:
    """The job's predictor of ``robot`` (its conditions: gravity for the Panda), with the job's
    test posture as ``test_q`` for the tests."""
    config = JobConfig.for_robot(robot)
    arm = load_robot(robot).arm
    normal = unit_direction(np.asarray(config.wall_normal, dtype=float), arm.m)
    predictor = config.predictor(arm, normal)
    predictor.test_q = np.asarray(config.test_q, dtype=float)  # type: ignore[attr-defined]
    return predictor


@pytest.mark.parametrize("robot", ["paper_3r", "panda"])
def test_the_worker_answers_as_the_job_process_does(robot: str) -> None:
    predictor = _predictor(robot)
    q = predictor.test_q
    cases = [(q, 1.0, 1.0), (q, 5.0, 0.5), (q + 0.05, 2.0, 1.0)]
    worker = JobWorker(predictor)
    try:
        assert worker.in_worker
        futures = [worker.submit("prediction", *case) for case in cases]  # answered in order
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
    worker = JobWorker(predictor)
    try:
        answer = worker.result(worker.submit("prediction", singular, 1.0, 1.0))
    finally:
        worker.close()
    assert answer == predictor.path_prediction(singular, 1.0, 1.0)
    assert "error" in answer[0] and answer[1] is None
    assert with_causes(answer, 1e-3) == (answer[0], {})


def test_a_killed_worker_costs_no_prediction(capfd) -> None:
    predictor = _predictor("paper_3r")
    q = predictor.test_q
    worker = JobWorker(predictor)
    try:
        first = worker.result(worker.submit("prediction", q, 1.0, 1.0))  # the worker is up
        os.kill(worker.pid, signal.SIGKILL)
        answers = [worker.result(worker.submit("prediction", q, h1, 1.0)) for h1 in (1.0, 3.0)]
    finally:
        worker.close()
    assert worker.lost is not None and not worker.in_worker
    assert "the job's worker process is lost" in capfd.readouterr().err
    assert answers[0] == first
    assert answers[1] == predictor.path_prediction(q, 3.0, 1.0)


def test_the_worker_answers_an_exception_with_the_exception() -> None:
    """serve() itself (the worker's loop) on in-memory streams: a request it cannot take is
    answered with its exception (raised again in the job) and the next one is served."""
    predictor = _predictor("paper_3r")
    q = list(predictor.test_q)
    requests = io.BytesIO()
    for value in (
        setup_message(predictor),
        ("prediction", (["x", 1, 2], 1.0, 1.0)),
        ("prediction", (q, 1.0, 1.0)),
    ):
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
    q = predictor.test_q
    worker = JobWorker(predictor, in_process=True)
    future = worker.submit("prediction", q, 1.0, 1.0)
    assert not worker.in_worker and future.done() and worker.pid is None
    assert worker.result(future) == predictor.path_prediction(q, 1.0, 1.0)
    worker.close()


def _window(arm, steps: int = 40) -> ImpactWindow:
    """A made-up impact window: the arm's nominal posture moving, contact halfway."""
    window = ImpactWindow(start_ns=5_000_000, end_ns=5_000_000 + steps * 1_000_000)
    joints, contacts = [], []
    for k in range(steps + 1):
        stamp = window.start_ns + k * 1_000_000
        msg = JointState(name=list(arm.joint_names))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.position = [v + 1e-3 * k for v in (1.0, -1.0, -1.0)]
        contact = ContactState(header=msg.header)
        contact.tip.x, contact.tip.y = 1.0 + 1e-4 * k, 0.5
        contact.wall_point.x, contact.wall_normal.x = 1.002, -1.0
        contact.penetration = max(0.0, 1e-4 * (k - steps // 2))
        contact.normal_force = 1e5 * contact.penetration
        for topic, m, into in (
            ("/joint_states", msg, joints),
            ("/impact_sim/contact", contact, contacts),
        ):
            into.append(RecordedMessage(topic, serialize_message(m), m, stamp))
    window.messages = {"/joint_states": joints, "/impact_sim/contact": contacts}
    return window


def test_the_worker_makes_the_scene_the_job_process_makes() -> None:
    predictor = _predictor("paper_3r")
    window = _window(predictor.arm)
    worker = JobWorker(predictor)
    try:
        scene = worker.result(worker.submit("scene", *raw_window(window)))
        with pytest.raises(ValueError, match="unknown kind of work 'plot'"):
            worker.submit("plot", 1)
    finally:
        worker.close()
    expected = window_scene(window, predictor.arm)
    # every message equal, field by field (not byte by byte: the CDR padding after a string
    # is not initialised by the serialiser, so two serialisations of one MarkerArray differ)
    for name, kind in (("tf_static", TFMessage), ("tf", TFMessage), ("markers", MarkerArray)):
        got, want = getattr(scene, name), getattr(expected, name)
        assert [t for t, _ in got] == [t for t, _ in want]
        assert [deserialize_message(b, kind) for _, b in got] == [
            deserialize_message(b, kind) for _, b in want
        ], name
    assert len(scene.tf) == len(scene.markers) > len(window.messages["/joint_states"]) // 2


def _gain_runs(count: int) -> list[ImpactRun]:
    """Fig. 6-like runs (h1 swept; what its figure reads)."""
    runs = []
    for i in range(count):
        metrics = ImpactMetrics(5e-4 - 2e-5 * i, 0.01, 50.0 - i, 0.02, True, 40)
        runs.append(
            ImpactRun(
                name=f"fig6_h1_{i}", experiment="fig6", q=[1.0, -1.0, -1.0], h1=float(i),
                h2=1.0, start_time=0.0, metrics=metrics,
                predicted={"peak_penetration": 5.1e-4 - 2e-5 * i},
                indices={}, predicted_linear={"peak_penetration": 5e-4 - 2e-5 * i},
            )
        )  # fmt: skip
    return runs


def test_figures_drawn_in_the_worker_are_the_job_process_figures(tmp_path, monkeypatch) -> None:
    """A figure drawn by the job's worker is the one the report draws itself, byte for byte;
    the report takes it instead of drawing it again (and then stops the worker), and draws one
    whose worker was lost."""
    predictor, runs = _predictor("paper_3r"), _gain_runs(4)
    here = render_experiment(None, "fig6", runs, tmp_path / "here", (1.0, 0.5), (-1.0, 0.0))
    monkeypatch.setattr(rendering, "IN_WORKER", ("fig6",))  # Fig. 4's GIF needs real CSVs

    worker = JobWorker(predictor)
    renders = FigureRenders(worker, (1.0, 0.5), (-1.0, 0.0), tmp_path / "worker", ["fig6"])
    assert not renders.started
    renders.start({"fig6": runs})
    assert renders.started and worker.in_worker
    (count, (drawn,)), = renders.collect().values()  # fmt: skip
    assert count == 4 and drawn.read_bytes() == here[0].read_bytes()
    drawn.unlink()  # the report takes the worker's figure: it does not draw it again
    out = drawn.parent
    assert report_figures(
        {"fig6": runs}, renders, lambda: predictor.arm, (1, 0.5), (-1, 0), out
    ) == [drawn]
    assert not drawn.exists() and not worker.in_worker  # the report stopped the worker

    lost = JobWorker(predictor)
    renders = FigureRenders(lost, (1.0, 0.5), (-1.0, 0.0), tmp_path / "lost", ["fig6"])
    lost._process.kill()  # the worker gone: the figure is drawn in this process
    renders.start({"fig6": runs})
    (path,) = report_figures(
        {"fig6": runs}, renders, lambda: predictor.arm, (1, 0.5), (-1, 0), tmp_path / "lost"
    )
    assert path.read_bytes() == here[0].read_bytes()
    lost.close()
