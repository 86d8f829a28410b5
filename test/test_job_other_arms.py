"""Other arms' main jobs end to end, reduced: the Panda's table scenario (its planner's
experiment; the rest in :mod:`test_job_panda_limits`) and the planar 4R.

Each runs ``python -m impact_bringup.job --robot ...`` (the code path of ``make run``) with a
few impacts through the same graph as the paper arm's (:mod:`test_main_job`), then checks the
summary, the CSVs and the figures, and decodes the recording with Foxglove's own readers: its
/tf, composed by a tf consumer of our own, puts the tip frame where /impact_sim/contact says the
tip is.
"""

from __future__ import annotations

import csv
import json

SCENE_TOPICS = {"/robot_description", "/tf_static", "/tf", "/impact_sim/markers"}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_panda_job_completes_and_reduces_the_penetration(reduced_arm_job, foxglove_read, tf_oracle):
    """The Panda's table scenario (issues 16, 23), reduced to the planner's experiment (the
    gate, the speed and the stability limit: :mod:`test_job_panda_limits`): the job runs it
    through the same graph as the paper arm's, its CSVs have one value per column, the
    planner's configurations penetrate less than the nominal one, and the linear model
    predicts every impact within 0.5 %."""
    run_dir = reduced_arm_job("panda", 14, "--experiments", "planner")
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is True
    runs = [r for runs in summary["experiments"].values() for r in runs]
    for run in runs:
        linear = run["predicted_linear"]["peak_penetration"]
        assert abs(linear / run["measured"]["peak_penetration"] - 1) < 0.005, run["name"]
    verdicts = {c["claim"]: c["verdict"] for c in summary["claims"]}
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
    # the 3-D scene of a spatial arm: /tf, /tf_static and the markers, as Foxglove reads them
    messages, counts = foxglove_read(
        run_dir / "recording.mcap", ("/tf", "/tf_static", "/impact_sim/contact")
    )
    assert counts == summary["recording"]["messages"]
    assert set(counts) >= SCENE_TOPICS
    tf_oracle(messages, "panda")


def test_planar_4r_recording_shows_the_arm(reduced_arm_job, foxglove_read, read_mcap, tf_oracle):
    """Issue 24 for the planar 4R arm: its reduced job's recording, read by both decoders (a
    few impacts in different postures: Fig. 4 at the nominal one, the planner's answers and
    their neighbours on the self-motion)."""
    run_dir = reduced_arm_job("planar_4r", 15, "--experiments", "fig4,planner", "--fig4-h1", "5")
    messages, _metadata = read_mcap(run_dir / "recording.mcap")
    assert {topic for topic, _t, _m in messages} >= SCENE_TOPICS
    checked, _worst = tf_oracle(messages, "planar_4r")
    assert checked == sum(1 for topic, _t, _m in messages if topic == "/impact_sim/markers")
    messages, _counts = foxglove_read(
        run_dir / "recording.mcap", ("/tf", "/tf_static", "/impact_sim/contact")
    )
    tf_oracle(messages, "planar_4r")
