"""The main job on walls other than the paper's, end to end, reduced.

Runs ``python -m impact_bringup.job --wall-point ... --wall-normal ...`` (the code path of
``make run``) with a few impacts and checks that the paper's test posture is brought onto the
wall, both elbow branches of the self-motion ran, and every figure and claim is there.
"""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from impact_common.testing import domain_env
from impact_dynamics.model.robots import load_robot

#: Walls other than the paper's (its wall is the reduced run above): an oblique one in front of
#: the arm and one above it. The paper's test configuration touches neither.
OTHER_WALLS = {
    "oblique": ("1.6,0.8", "-0.8,-0.6"),
    "above": ("0.5,2.4", "0,-1"),
}


@pytest.mark.parametrize("wall", sorted(OTHER_WALLS))
def test_job_completes_for_another_wall(wall, tmp_path, job_command):
    point, normal = OTHER_WALLS[wall]
    proc = subprocess.run(
        job_command(tmp_path, "--experiments", "fig4,fig78,planner", "--fig4-h1", "0,2",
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
