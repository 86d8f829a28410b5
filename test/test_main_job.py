"""The main job end to end, reduced: separate node processes, real impacts, files checked back.

Runs ``python -m impact_bringup.main`` (the code path of ``make run``) with a few impacts, then
reads the MCAP back through the mcap_ros2 decoder and checks it against the CSVs, the figures
and summary.json. A second test interrupts a run with SIGINT and checks that what was recorded
is readable and the folder is marked incomplete. For each robot (paper arm, planar 4R, Panda)
the recording is also decoded with Foxglove's own readers, and its /tf, composed by a tf
consumer of our own, puts the tip frame where /impact_sim/contact says the tip is.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from PIL import Image
from visualization_msgs.msg import Marker

from impact_common.testing import domain_env
from impact_common.tf_consumer import TfTree
from impact_dynamics import ArmModel
from impact_dynamics.model.arm import default_urdf_path
from impact_dynamics.model.robots import load_robot

TOPICS = {
    "/joint_states",
    "/wall/wrench",
    "/impact_sim/contact",
    "/joint_commands",
    "/impact_controller/state",
}
SCENE_TOPICS = {"/robot_description", "/tf_static", "/tf", "/impact_sim/markers"}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _job(output: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "impact_bringup.main", "--output", str(output), *args]


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def assert_tf_gives_the_contact_tip(messages: list, robot: str) -> tuple[int, float]:
    """Every recorded /tf, composed with the /tf_static before it, puts the robot's tip frame
    on the tip of the /impact_sim/contact of the same stamp (< 1e-9 m); returns (checked /tf
    messages, worst distance [m]).

    ``messages``: (topic, log time [ns], msg) in log-time order, from either decoder.
    """
    arm = load_robot(robot).arm
    tip_frame = arm.model.frames[arm.tip_frame_id].name
    joints = {(j.find("parent").get("link"), j.find("child").get("link")): j.get("type")
              for j in ET.parse(arm.urdf_path).getroot().iter("joint")}  # fmt: skip
    fixed = {pair for pair, kind in joints.items() if kind == "fixed"}
    contact = {t: m for topic, t, m in messages if topic == "/impact_sim/contact"}
    tree, checked, worst, statics = TfTree(), 0, 0.0, 0
    for topic, t, m in messages:
        if topic == "/tf_static":
            assert {(x.header.frame_id, x.child_frame_id) for x in m.transforms} == fixed
            tree.add(m.transforms)
            statics += 1
        elif topic == "/tf":
            assert statics, "a /tf before any /tf_static"
            pairs = {(x.header.frame_id, x.child_frame_id) for x in m.transforms}
            assert pairs == set(joints) - fixed and len(m.transforms) == arm.n  # every moving link
            assert all(_ns(x.header.stamp) == t for x in m.transforms)
            tree.add(m.transforms)
            _R, tip = tree.pose(tip_frame)
            c = contact[t]
            world = np.zeros(3)
            world[list(arm.task_axes)] = (c.tip.x, c.tip.y, c.tip.z)[: arm.m]
            distance = float(np.linalg.norm(tip - world))
            assert distance < 1e-9, (robot, t, distance)
            worst = max(worst, distance)
            checked += 1
    assert checked > 0 and statics > 0
    return checked, worst


def _read_mcap(path: Path):
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        messages = [
            (channel.topic, message.log_time, msg)
            for _s, channel, message, msg in reader.iter_decoded_messages()
        ]
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return messages, metadata


@pytest.fixture(scope="module")
def reduced_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("results")
    proc = subprocess.run(
        _job(out, "--experiments", "fig4,fig6,planner", "--fig4-h1", "0,2", "--h1", "0,1,4",
             "--duration", "0.06"),
        capture_output=True, text=True, timeout=600, env=domain_env(11),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    (run_dir,) = list(out.iterdir())
    assert "run complete" in proc.stdout and str(run_dir) in proc.stdout
    return run_dir


def test_run_folder_is_complete(reduced_run):
    summary = json.loads((reduced_run / "summary.json").read_text())
    assert summary["complete"] is True and summary["error"] is None
    assert not (reduced_run / "INCOMPLETE").exists()
    # fig6: the 3 asked for and 2 up to the stability limit; planner: 3 answers and 3 checks
    assert [len(summary["experiments"][k]) for k in ("fig4", "fig6", "planner")] == [2, 5, 6]


def test_mcap_has_every_topic_and_matches_the_summary(reduced_run):
    summary = json.loads((reduced_run / "summary.json").read_text())
    messages, metadata = _read_mcap(reduced_run / "recording.mcap")
    counts: dict[str, int] = {}
    for topic, _t, _m in messages:
        counts[topic] = counts.get(topic, 0) + 1
    assert set(counts) == TOPICS | SCENE_TOPICS
    assert counts == summary["recording"]["messages"]
    impacts = [r for runs in summary["experiments"].values() for r in runs]
    assert len(metadata) == len(impacts)
    for run in impacts:
        meta = metadata[f"impact/{run['name']}"]
        start, end = int(meta["start_ns"]), int(meta["end_ns"])
        in_window = [
            m for topic, t, m in messages if start <= t <= end and topic == "/joint_states"
        ]
        # 1 kHz: one state per ms of the window, nothing lost.
        assert len(in_window) == run["messages"]["/joint_states"] == round((end - start) / 1e6) + 1
        for topic in TOPICS:
            assert run["messages"][topic] == len(in_window), topic


def test_csv_matches_the_recording(reduced_run):
    summary = json.loads((reduced_run / "summary.json").read_text())
    messages, metadata = _read_mcap(reduced_run / "recording.mcap")
    run = summary["experiments"]["fig6"][-1]
    meta = metadata[f"impact/{run['name']}"]
    start, end = int(meta["start_ns"]), int(meta["end_ns"])
    contact = [
        m for topic, t, m in messages if topic == "/impact_sim/contact" and start <= t <= end
    ]
    with open(run["csv"], newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == len(contact)
    for row, msg in zip(rows, contact, strict=True):
        assert float(row["penetration"]) == pytest.approx(msg.penetration, abs=1e-15)
        assert float(row["normal_force"]) == pytest.approx(msg.normal_force, abs=1e-9)
    peak = max(float(r["penetration"]) for r in rows)
    measured = run["measured"]["peak_penetration"]
    # The summary's peak is the largest within-step peak of the recording: never below a sample
    assert measured == max(float(r["peak_penetration"]) for r in rows)
    assert measured >= peak
    linear = run["predicted_linear"]["peak_penetration"]
    assert linear == pytest.approx(measured, rel=5e-3)


def test_recording_shows_the_arm_in_every_impact(reduced_run):
    summary = json.loads((reduced_run / "summary.json").read_text())
    messages, metadata = _read_mcap(reduced_run / "recording.mcap")
    (description,) = [m for topic, _t, m in messages if topic == "/robot_description"]
    assert description.data == default_urdf_path().read_text()
    arrays = [(t, m) for topic, t, m in messages if topic == "/impact_sim/markers"]
    contact = {t: m for topic, t, m in messages if topic == "/impact_sim/contact"}
    arm = ArmModel()
    for run in (r for runs in summary["experiments"].values() for r in runs):
        meta = metadata[f"impact/{run['name']}"]
        start, end = int(meta["start_ns"]), int(meta["end_ns"])
        window = [(t, m) for t, m in arrays if start <= t <= end]
        # At least 50 Hz of sim time over the whole window (it is 500 Hz).
        assert len(window) >= 50 * (end - start) / 1e9, run["name"]
        assert window[0][0] == start
        assert max(b - a for (a, _), (b, _) in itertools.pairwise(window)) <= 20e6
        pushed = 0
        for t, array in window:
            markers = {m.ns: m for m in array.markers}
            assert all(m.header.frame_id == "world" for m in array.markers)
            stamp = markers["links"].header.stamp
            assert stamp.sec * 1_000_000_000 + stamp.nanosec == t
            # The links end at the recorded tip, the arrow is the recorded force at 0.01 m/N.
            tip = markers["links"].points[-1]
            c = contact[t]
            assert math.dist((tip.x, tip.y), (c.tip.x, c.tip.y)) < 1e-9
            force = markers["force"]
            if c.normal_force > 0:
                tail, head = force.points
                assert force.action == Marker.ADD
                assert (head.x - tail.x) == pytest.approx(0.01 * c.normal_force * c.wall_normal.x)
                pushed += 1
            else:
                assert force.action == Marker.DELETE
        # every state in contact is drawn, so every impact shows the wall pushing back
        in_contact = sum(1 for t, c in contact.items() if start <= t <= end and c.normal_force > 0)
        assert pushed == in_contact, run["name"]
        # only a contact shorter than the 1 ms step can fall between two recorded states
        if (run["measured"]["contact_duration"] or 1.0) > 1.5e-3:
            assert pushed > 0, run["name"]
        # The drawn arm is the recorded configuration.
        q = run["q_deg"]
        first = window[0][1].markers[0].points
        pts = arm.link_points([math.radians(v) for v in q])
        assert math.dist((first[0].x, first[0].y), pts[0, :2]) < 1e-9
    checked, _worst = assert_tf_gives_the_contact_tip(messages, "paper_3r")
    assert checked == len(arrays)  # a /tf with every MarkerArray


def test_recording_decodes_with_foxglove_readers(reduced_run, foxglove_read):
    messages, counts = foxglove_read(
        reduced_run / "recording.mcap", ("/tf", "/tf_static", "/impact_sim/contact")
    )
    summary = json.loads((reduced_run / "summary.json").read_text())
    assert counts == summary["recording"]["messages"]
    assert_tf_gives_the_contact_tip(messages, "paper_3r")


def test_fig4_animation_exists(reduced_run):
    gif = reduced_run / "figures" / "fig4_impacts.gif"
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.is_animated
        assert image.n_frames == 60  # 61 states in 60 ms, at most 60 frames
        assert image.size[0] >= 600


def test_figures_exist(reduced_run):
    pngs = sorted((reduced_run / "figures").glob("*.png"))
    assert {p.name for p in pngs} == {
        "fig4_tip_motion_vs_h1.png",
        "fig6_penetration_vs_h1.png",
        "error_budget_1d.png",
    }
    for png in pngs:
        data = png.read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000


def test_summary_numbers_follow_physics(reduced_run):
    summary = json.loads((reduced_run / "summary.json").read_text())
    fig6 = sorted(summary["experiments"]["fig6"], key=lambda r: r["h1"])
    undamped = fig6[0]
    assert undamped["h1"] == 0.0
    # No damping: v0 sqrt(m/K) with the mass the frictionless wall feels, 1/(uᵀ J H⁻¹ Jᵀ u)
    # at the paper's configuration, from Pinocchio here, not from the job (within 1 %).
    arm = ArmModel()
    kin = arm.kinematics(np.radians(undamped["q_deg"]))
    u = np.array([1.0, 0.0])  # the paper's wall: n = (−1, 0)
    m = 1.0 / float(u @ kin.J @ kin.H_inv @ kin.J.T @ u)
    assert m == pytest.approx(4.465, abs=1e-3)
    expected = 0.1 * (m / 1e5) ** 0.5
    assert undamped["measured"]["peak_penetration"] == pytest.approx(expected, rel=0.01)
    peaks = [r["measured"]["peak_penetration"] for r in fig6]
    assert peaks == sorted(peaks, reverse=True)
    # Each verdict follows from the measured numbers, recomputed here.
    verdicts = {c["claim"]: c["verdict"] for c in summary["claims"]}
    (monotonic,) = [v for k, v in verdicts.items() if k.startswith("Increasing h1")]
    decreasing = all(a > b for a, b in itertools.pairwise(peaks))
    assert monotonic == ("held" if decreasing else "not held")
    planner = {
        r["name"]: r["measured"]["peak_penetration"] for r in summary["experiments"]["planner"]
    }
    paper = planner["planner_paper_configuration"]
    for criterion, words in (("a_x", "a_x reduces"), ("peak_penetration", "least predicted")):
        (verdict,) = [v for k, v in verdicts.items() if words in k]
        better = planner[f"planner_{criterion}_optimum"] < paper
        assert verdict == ("held" if better else "not held"), (criterion, verdict)
    assert set(verdicts.values()) <= {"held", "not held"}


#: Walls other than the paper's (its wall is the reduced run above): an oblique one in front of
#: the arm and one above it. The paper's test configuration touches neither.
OTHER_WALLS = {
    "oblique": ("1.6,0.8", "-0.8,-0.6"),
    "above": ("0.5,2.4", "0,-1"),
}


@pytest.mark.parametrize("wall", sorted(OTHER_WALLS))
def test_job_completes_for_another_wall(wall, tmp_path):
    point, normal = OTHER_WALLS[wall]
    proc = subprocess.run(
        _job(tmp_path, "--experiments", "fig4,fig78,planner", "--fig4-h1", "0,2",
             "--sweep-points", "3", "--duration", "0.06",
             "--wall-point", point, "--wall-normal", normal),
        capture_output=True, text=True, timeout=600, env=domain_env(13),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    (run_dir,) = list(tmp_path.iterdir())
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is True and not (run_dir / "INCOMPLETE").exists()
    # The paper's test posture is brought onto this wall's contact point by inverse kinematics
    # (the baseline of every arm): Fig. 4 and the planner's baseline run there, on the wall.
    assert summary["skipped"] == []
    arm = load_robot("paper_3r").arm
    fig4 = summary["experiments"]["fig4"]
    assert [r["name"] for r in fig4] == ["fig4_h1_0", "fig4_h1_2"]
    for run in (*fig4, *summary["experiments"]["planner"]):
        tip = arm.tip_position(np.radians(run["q_deg"]))
        assert np.linalg.norm(tip - np.array(point.split(","), float)) < 1e-6, run["name"]
    # Both elbow branches of the self-motion ran, and the planner's two optima.
    branches = {r["branch"] for r in summary["experiments"]["fig78"]}
    assert branches == {1, -1}
    assert {r["name"] for r in summary["experiments"]["planner"]} == {
        "planner_a_x_optimum",
        "planner_peak_penetration_optimum",
        "planner_paper_configuration",
        "planner_neighbour_minus",
        "planner_neighbour_plus",
        "planner_sweep_best",
    }
    for run in (*summary["experiments"]["fig78"], *summary["experiments"]["planner"]):
        assert run["measured"]["peak_penetration"] > 0
    pngs = {p.name for p in (run_dir / "figures").glob("*.png")}
    assert pngs == {
        "fig4_tip_motion_vs_h1.png",
        "fig7_penetration_vs_kx_over_mx.png",
        "fig8_penetration_vs_ax.png",
        "error_budget_1d.png",
    }
    verdicts = {c["claim"]: c["verdict"] for c in summary["claims"]}
    assert set(verdicts.values()) <= {"held", "not held"}
    judged = [c for c in summary["claims"] if c["verdict"] in ("held", "not held")]
    assert any("largest a_x" in c["claim"] and "Fig. 8" in c["claim"] for c in judged)


def test_ctrl_c_mid_sweep_keeps_a_readable_recording(tmp_path):
    proc = subprocess.Popen(
        _job(tmp_path, "--experiments", "fig6", "--h1", ",".join(["1"] * 40)),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=domain_env(12),
        # a Ctrl-C reaches the job even when this test runs in a background shell job, whose
        # children inherit SIGINT ignored (Python then installs no KeyboardInterrupt handler)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    seen = []
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        seen.append(line)
        if "[  3/" in line:
            break
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, "".join(seen) + out
    (run_dir,) = list(tmp_path.iterdir())
    assert (run_dir / "INCOMPLETE").exists()
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is False and "interrupted" in summary["error"]
    done = summary["experiments"]["fig6"]
    assert len(done) >= 3
    messages, metadata = _read_mcap(run_dir / "recording.mcap")
    assert len(metadata) == len(done)
    assert sum(1 for topic, _t, _m in messages if topic == "/joint_states") == sum(
        r["messages"]["/joint_states"] for r in done
    )


def _reduced_arm_job(tmp_path, robot: str, domain_offset: int, *options: str):
    """Run another arm's job, reduced (2 sweep points, 60 ms windows); its run folder."""
    proc = subprocess.run(
        _job(tmp_path, "--robot", robot, "--sweep-points", "2", "--duration", "0.06", *options),
        capture_output=True, text=True, timeout=600, env=domain_env(domain_offset),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    (run_dir,) = list(tmp_path.iterdir())
    return run_dir


def test_panda_job_completes_and_reduces_the_penetration(tmp_path, foxglove_read):
    """The Panda's table scenario (issues 16, 23), reduced: the job runs the paper arm's
    experiments through the same graph, its CSVs have one value per column, the planner's
    configurations penetrate less than the nominal one, the linear model predicts every
    impact within 0.5 %, and the stability limit is where the held loop's
    spectral radius crosses 1 (stable below, growing beyond)."""
    run_dir = _reduced_arm_job(
        tmp_path, "panda", 14, "--experiments", "fig6,planner,stability", "--h1", "0,1"
    )
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is True
    runs = [r for runs in summary["experiments"].values() for r in runs]
    for run in runs:  # every impact, saturated and beyond the stability limit ones included
        linear = run["predicted_linear"]["peak_penetration"]
        assert abs(linear / run["measured"]["peak_penetration"] - 1) < 0.005, run["name"]
    (beyond,) = summary["experiments"]["stability"]
    assert beyond["radius_below"] < 1.0 < beyond["radius_above"]
    assert {r["name"] for r in summary["experiments"]["fig6"]} >= {"fig6_h1_0", "fig6_h1_1"}
    verdicts = {c["claim"]: c["verdict"] for c in summary["claims"]}
    (stable,) = [v for k, v in verdicts.items() if "sampled loop is stable" in k]
    assert stable == "held"
    assert any("the nominal configuration" in k for k in verdicts)
    planner = {r["name"]: r for r in summary["experiments"]["planner"]}
    # a four-dimensional self-motion: a neighbour each way along each null-space direction
    assert sum(name.startswith("planner_neighbour") for name in planner) == 8
    nominal = planner["planner_paper_configuration"]["measured"]["peak_penetration"]
    for name in ("planner_a_x_optimum", "planner_peak_penetration_optimum"):
        run = planner[name]
        assert len(run["q_deg"]) == 7
        assert 0 < run["measured"]["peak_penetration"] < nominal, name
    with open(planner["planner_a_x_optimum"]["csv"], newline="") as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], rows[1:]
    assert "tip_z" in header and "q7" in header
    assert body and all(len(row) == len(header) for row in body)
    assert (run_dir / "figures" / "fig6_penetration_vs_h1.png").read_bytes().startswith(PNG_MAGIC)
    # the 3-D scene of a spatial arm: /tf, /tf_static and the markers, as Foxglove reads them
    messages, counts = foxglove_read(
        run_dir / "recording.mcap", ("/tf", "/tf_static", "/impact_sim/contact")
    )
    assert counts == summary["recording"]["messages"]
    assert set(counts) >= SCENE_TOPICS
    assert_tf_gives_the_contact_tip(messages, "panda")


def test_planar_4r_recording_shows_the_arm(tmp_path, foxglove_read):
    """Issue 24 for the planar 4R arm: its reduced job's recording, read by both decoders (a
    few impacts in different postures: Fig. 4 at the nominal one, the planner's answers and
    their neighbours on the self-motion)."""
    run_dir = _reduced_arm_job(
        tmp_path, "planar_4r", 15, "--experiments", "fig4,planner", "--fig4-h1", "5"
    )
    messages, _metadata = _read_mcap(run_dir / "recording.mcap")
    assert {topic for topic, _t, _m in messages} >= SCENE_TOPICS
    checked, _worst = assert_tf_gives_the_contact_tip(messages, "planar_4r")
    assert checked == sum(1 for topic, _t, _m in messages if topic == "/impact_sim/markers")
    messages, _counts = foxglove_read(
        run_dir / "recording.mcap", ("/tf", "/tf_static", "/impact_sim/contact")
    )
    assert_tf_gives_the_contact_tip(messages, "planar_4r")
