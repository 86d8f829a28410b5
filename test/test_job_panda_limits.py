"""The Panda's main job, reduced, for the experiments at its limits: Fig. 6 up to the sampled
loop's stability limit and one impact beyond it, the controller's ``on_contact`` gate and the
safe approach speed (its planner's experiment: :mod:`test_job_other_arms`). A job of its own, so
that the two halves of the Panda's reduced job run beside each other.
"""

from __future__ import annotations

import json

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_panda_job_at_its_limits_holds_the_gate_speed_and_stability_claims(reduced_arm_job):
    """The Panda's table scenario (issues 16, 23, 33, 35), reduced: every impact predicted
    within 0.5 % (saturated and beyond the stability limit ones included), the stability limit
    where the held loop's spectral radius crosses 1 (stable below, growing beyond), and the
    gate and the safe speed confirmed through the same graph."""
    run_dir = reduced_arm_job(
        # 0.1 s windows: under gravity the compensation takes part of the wrist's limits, and
        # the loop beyond the stability limit, saturated sooner, grows past 0.5 only after 60 ms
        "panda", 16, "--experiments", "fig6,stability,other_gate,safe_speed", "--h1", "0,1",
        "--duration", "0.1"
    )  # fmt: skip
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
    # the controller's default gate and the safe approach speed, through the same graph
    (gate,) = [v for k, v in verdicts.items() if "`on_contact` gate" in k]
    (speed,) = [v for k, v in verdicts.items() if "max_approach_speed for F_max" in k]
    assert gate == "held" and speed == "held"
    assert len(summary["experiments"]["other_gate"]) == 3
    assert summary["experiments"]["safe_speed"], "no safe-speed impact ran"
    assert (run_dir / "figures" / "fig6_penetration_vs_h1.png").read_bytes().startswith(PNG_MAGIC)
