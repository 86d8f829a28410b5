"""The study (issue 26): the in-process case against independent references, the resumable
store, a worker really killed mid-study, a rerun that does no work, and bad input (clusters
started by hand, over TLS, and lost mid-study: test_study_cluster.py).

The engine tests share one local Dask cluster of two worker processes (module fixture); their
studies are 3 × 3 grids on the paper's arm (a case is a few tenths of a second).
"""

from __future__ import annotations

import math
import os
import re
import signal
from pathlib import Path

import numpy as np
import pytest

from impact_bringup.study.case import StudySpec, run_case
from impact_bringup.study.cli import main as study_main
from impact_bringup.study.cli import run_study
from impact_bringup.study.engine import StudyEngine
from impact_bringup.study.lockstep_impact import lockstep_impact
from impact_bringup.study.store import ResultStore
from impact_bringup.study.surface import StudyPoint, SurfaceError, csv_points, plane_grid
from impact_control.law import ContactGate, ImpactControlLaw
from impact_dynamics import ArmModel, operational_inertia
from impact_dynamics.law.damping import scaled_damping_torque
from impact_sim.accuracy import reference_controlled_impact
from impact_sim.contact import Wall
from impact_sim.reset import net_motion_velocity
from impact_sim.stepper import Stepper

ROOT = Path(__file__).resolve().parents[1]
PAPER = StudySpec(robot="paper_3r", starts=16)
#: nine walls around the paper's: three points along x = 2 m, three depths
PAPER_GRID = plane_grid((2.0, 0.0), (-1.0, 0.0), (0.6, 0.1), (3, 3))


def _rows(store: ResultStore) -> dict[str, dict[str, str]]:
    return {r["case"]: r for r in store.rows()}


# --- the in-process case against independent references ------------------------------------
@pytest.mark.parametrize("h1", [1.0, 20.0])
def test_lockstep_impact_matches_dop853_with_the_held_law(h1: float) -> None:
    """The stepper + law loop against scipy's DOP853 on ArmModel's dynamics with the law of
    eqs. 16-20 from the numpy reference functions, held over each 1 ms period."""
    arm = ArmModel()
    q = np.radians([60.0, -60.0, -60.0])
    wall = Wall((2.0, 0.0), (-1.0, 0.0))
    kd = np.array([200.0, 150.0, 100.0])

    def torque(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        kin = arm.kinematics(q)
        op = operational_inertia(kin.J, kin.H_inv)
        return scaled_damping_torque(kd, dq, kin.J, op.J_H_pinv, h1, 1.0).total

    reference = reference_controlled_impact(
        arm, wall, q, net_motion_velocity(arm, q, 0.1, wall), torque, t_end=0.04,
        rtol=1e-10, atol=1e-13,
    )  # fmt: skip
    law = ImpactControlLaw(arm, kd=kd, h1=h1, h2=1.0, torque_limit=(1e6,) * 3)
    ours = lockstep_impact(
        Stepper(arm, wall), law, ContactGate("always", 1.0, 0.05), q,
        approach_speed=0.1, duration=0.04,
    ).metrics  # fmt: skip
    assert ours.peak_penetration == pytest.approx(reference.peak_penetration, rel=1e-7)
    assert ours.time_of_peak == pytest.approx(reference.time_of_peak, abs=1e-7)
    if math.isfinite(reference.contact_end):
        assert ours.contact_duration == pytest.approx(reference.duration, abs=1e-6)


def _job_peaks(path: Path) -> dict[str, float]:
    """impact → simulated peak [mm] from a main job's committed results.md."""
    rows = re.findall(r"^(\w+)\s+\S+\s+\S+\s+([0-9.]+)\s", path.read_text(), re.MULTILINE)
    return {name: float(peak) for name, peak in rows}


def test_a_panda_case_gives_the_peaks_of_the_ros_lockstep_job() -> None:
    """At the Panda's default wall the case's plans and nominal configuration hit as hard as
    the main job's planner, baseline and node pair measured them over DDS (docs/panda)."""
    job = _job_peaks(ROOT / "docs" / "panda" / "results.md")
    point = StudyPoint(0, 0, 0, 0.0, 0.0, (0.5, 0.0, 0.2), (0.0, 0.0, 1.0))
    row = run_case(StudySpec(robot="panda"), point)
    assert row["status"] == "ok", row["reason"]
    for column, impact in (
        ("plan_a_x_simulated_peak", "planner_a_x_optimum"),
        ("plan_peak_penetration_simulated_peak", "planner_peak_penetration_optimum"),
        ("nominal_simulated_peak", "planner_paper_configuration"),
    ):
        assert row[column] * 1e3 == pytest.approx(job[impact], abs=1.5e-4), column


# --- the store -------------------------------------------------------------------------------
def test_the_store_cuts_a_partial_last_line_and_never_writes_a_case_twice(tmp_path: Path) -> None:
    columns = ("case", "value")
    study = {"key": "k"}
    store = ResultStore(tmp_path, columns, study)
    assert store.add({"case": "a", "value": 0.1})
    assert not store.add({"case": "a", "value": 0.2})
    with open(store.path, "a") as fh:  # a driver killed while writing
        fh.write("b,0.")
    again = ResultStore(tmp_path, columns, study)
    assert again.done == {"a"}
    assert again.rows() == [{"case": "a", "value": "0.1"}]
    with pytest.raises(RuntimeError, match="another study"):
        ResultStore(tmp_path, columns, {"key": "other"})


# --- the engine: a rerun, a killed worker ---------------------------------------------------
@pytest.fixture(scope="module")
def engine():
    with StudyEngine(workers=2) as running:
        yield running


@pytest.fixture(scope="module")
def finished(engine: StudyEngine, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The paper-arm study run once to the end, undisturbed."""
    out = tmp_path_factory.mktemp("study")
    _, result = run_study(PAPER, PAPER_GRID, out, engine=engine, quiet=True)
    assert result.computed == len(PAPER_GRID) and not result.failed
    return out


def test_a_rerun_of_a_finished_study_does_no_work(finished: Path) -> None:
    before = (finished / "results.csv").read_bytes()
    # nothing listens at this address: contacting any engine would fail
    store, result = run_study(PAPER, PAPER_GRID, finished, address="tcp://127.0.0.1:1", quiet=True)
    assert result.computed == 0
    assert (finished / "results.csv").read_bytes() == before
    assert len(store.rows()) == len(PAPER_GRID)


def test_a_worker_killed_mid_study_loses_and_duplicates_nothing(
    engine: StudyEngine, finished: Path, tmp_path: Path
) -> None:
    victims = engine.worker_pids()
    killed: list[int] = []

    def kill_one(done: int, total: int) -> None:
        if done == 2 and not killed:
            os.kill(victims[0], signal.SIGKILL)
            killed.append(victims[0])

    store, result = run_study(
        PAPER, PAPER_GRID, tmp_path, engine=engine, quiet=True, on_row=kill_one
    )
    assert killed, "the study ended before a worker was killed"
    with pytest.raises(ProcessLookupError):
        os.kill(killed[0], 0)
    assert not result.failed
    # every case exactly once in the file, the same rows as the undisturbed run
    cases = [line.split(",")[0] for line in store.path.read_text().splitlines()[1:]]
    assert sorted(cases) == sorted(p.case_id for p in PAPER_GRID)
    undisturbed = ResultStore(finished, PAPER.columns(), {"key": PAPER.key()})
    assert _rows(store) == _rows(undisturbed)
    # the nanny started a new worker in place of the killed one
    assert killed[0] not in engine.worker_pids()


# --- bad input -------------------------------------------------------------------------------
def test_an_unreachable_point_and_a_bad_normal_are_skipped_with_the_reason(tmp_path: Path) -> None:
    far = StudyPoint(0, 0, 0, 0.0, 0.0, (9.0, 0.0), (-1.0, 0.0))
    row = run_case(PAPER, far)
    assert row["status"] == "skipped"
    assert "no plan" in row["reason"] and "unreachable" in row["reason"]
    assert "nominal: unreachable from the posture" in row["reason"]
    points = tmp_path / "points.csv"
    points.write_text("x,y,nx,ny\n2.0,0.0,-1.0,0.0\n2.0,0.1,0.0,0.0\n2.0,0.2,nan,1\n")
    read = csv_points(points, 2)
    assert [p.problem.startswith("bad normal") for p in read] == [False, True, True]
    skipped = run_case(PAPER, read[1])
    assert skipped["status"] == "skipped" and "non-zero" in skipped["reason"]
    assert run_case(PAPER, read[0])["status"] == "ok"


def test_finite_extremes_give_a_row_each_never_an_exception(tmp_path: Path) -> None:
    """Points and normals at the ends of the floats (±1e308, 5e-324, -0.0) beside NaN and inf:
    every point is a row (planned, or skipped with its reason), no case raises; a normal of
    1e308 or 5e-324 components is the direction it points in, a -0.0 one is refused as zero."""
    rows = ["x,y,nx,ny"]
    for v in (1e308, -1e308, 5e-324, -0.0, math.nan, math.inf):
        rows += [f"{v},0.0,-1,0", f"2.0,0.0,{-abs(v) if v == v else v},0", f"2.0,0.0,{v},{v}"]
    path = tmp_path / "extremes.csv"
    path.write_text("\n".join(rows) + "\n")
    points = csv_points(path, 2)
    assert len(points) == len(rows) - 1
    huge = next(p for p in points if p.normal[0] == -1.0 and p.point == (2.0, 0.0))
    assert huge.problem == "" and huge.normal == (-1.0, 0.0)  # -1e308 read as the unit -x
    tiny = [p for p in points if p.point == (2.0, 0.0) and p.problem == ""]
    assert all(math.isclose(math.hypot(*p.normal), 1.0) for p in tiny)
    for point in points:
        row = run_case(PAPER, point)
        assert row["status"] in ("ok", "partial", "skipped"), row
        if row["status"] == "skipped":
            assert row["reason"], row
    far = next(p for p in points if p.point == (1e308, 0.0))
    assert "outside" in run_case(PAPER, far)["reason"]
    zero = next(p for p in points if p.point == (2.0, 0.0) and p.normal == (-0.0, -0.0))
    assert "non-zero" in zero.problem


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("x,y,nx\n2,0,-1\n", "missing ny"),
        ("x,y,nx,ny\n2,zero,-1,0\n", "line 2: not a number"),
        ("x,y,nx,ny\n", "no points"),
    ],
)
def test_a_bad_csv_is_refused_with_its_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(SurfaceError, match=message):
        csv_points(path, 2)


def test_the_command_refuses_bad_surfaces_with_a_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SurfaceError, match="non-zero"):
        plane_grid((0.5, 0.0, 0.2), (0.0, 0.0, 0.0), (0.4, 0.4), (2, 2))
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    code = study_main(["--robot", "paper_3r", "--points", str(bad), "--out", str(tmp_path)])
    assert code == 2
    assert "missing nx, ny" in capsys.readouterr().err
    assert study_main(["--robot", "panda", "--normal", "0", "0", "0", "--out", str(tmp_path)]) == 2


def test_ros2_run_finds_the_study_command() -> None:
    """``ros2 run impact_bringup impact_study`` resolves to the installed executable."""
    import subprocess

    from impact_common.processes import executable_path

    done = subprocess.run(
        [str(executable_path("impact_bringup", "impact_study")), "--help"],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "--address" in done.stdout and "--points" in done.stdout
