"""The paper arm's main job end to end, reduced: node processes, real impacts, files checked back.

Runs ``python -m impact_bringup.job`` (the code path of ``make run``) with a few impacts once
for the module, then reads the MCAP back through the mcap_ros2 decoder and checks it against
the CSVs, the figures and summary.json. The recording is also decoded with Foxglove's own
readers, and its /tf, composed by a tf consumer of our own, puts the tip frame where
/impact_sim/contact says the tip is. Other walls: :mod:`test_job_other_walls`; other arms:
:mod:`test_job_other_arms`; a job interrupted or losing a node: :mod:`test_fault_job`.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from visualization_msgs.msg import Marker

from impact_common.testing import domain_env
from impact_dynamics import ArmModel
from impact_dynamics.model.arm import default_urdf_path

TOPICS = {
    "/joint_states",
    "/wall/wrench",
    "/impact_sim/contact",
    "/joint_commands",
    "/impact_controller/state",
}
SCENE_TOPICS = {"/robot_description", "/tf_static", "/tf", "/impact_sim/markers"}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def reduced_run(tmp_path_factory, job_command) -> Path:
    out = tmp_path_factory.mktemp("results")
    proc = subprocess.run(
        job_command(out, "--experiments", "fig4,fig6,planner", "--fig4-h1", "0,2", "--h1", "0,1,4",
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


def test_mcap_has_every_topic_and_matches_the_summary(reduced_run, read_mcap):
    summary = json.loads((reduced_run / "summary.json").read_text())
    messages, metadata = read_mcap(reduced_run / "recording.mcap")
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


def test_csv_matches_the_recording(reduced_run, read_mcap):
    summary = json.loads((reduced_run / "summary.json").read_text())
    messages, metadata = read_mcap(reduced_run / "recording.mcap")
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


def test_recording_shows_the_arm_in_every_impact(reduced_run, read_mcap, tf_oracle):
    summary = json.loads((reduced_run / "summary.json").read_text())
    messages, metadata = read_mcap(reduced_run / "recording.mcap")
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
    checked, _worst = tf_oracle(messages, "paper_3r")
    assert checked == len(arrays)  # a /tf with every MarkerArray


def test_recording_decodes_with_foxglove_readers(reduced_run, foxglove_read, tf_oracle):
    messages, counts = foxglove_read(
        reduced_run / "recording.mcap", ("/tf", "/tf_static", "/impact_sim/contact")
    )
    summary = json.loads((reduced_run / "summary.json").read_text())
    assert counts == summary["recording"]["messages"]
    tf_oracle(messages, "paper_3r")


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
