"""Issue 22: the same lockstep impact to the last digit under any executor, in one process or
as separate processes, with no step taken on a timeout.

The issue's case: the planner's a_x configuration for the paper's wall, the simulator reset
there with the net-only approach at 0.1 m/s, the controller at h1 = 5, h2 = 1, 400 steps read
from /impact_sim/contact. The reference is one SingleThreadedExecutor run; every other run,
five per executor kind, must give the same peak to 1e-12 relative. Wall times are printed
(speed is the bench's business, not a pass/fail criterion here).
"""

from __future__ import annotations

import pytest

from impact_bringup.testing import Impact, ImpactRig

CONTROLLER = {"h1": 5.0, "h2": 1.0}
DURATION = 0.4  # 400 steps of 1 ms
RUNS = 5
WALL = {"contact_point": (2.0, 0.0), "wall_normal": (-1.0, 0.0), "h1": 5.0}


def _impacts(rig: ImpactRig, runs: int = RUNS) -> tuple[list[Impact], object]:
    plan = rig.plan(**WALL)
    return [rig.impact(plan.configuration.position, DURATION) for _ in range(runs)], plan


@pytest.fixture(scope="module")
def reference() -> float:
    """The single-threaded peak (one run) [m]."""
    rig = ImpactRig("single_threaded", controller=CONTROLLER)
    try:
        (impact,), _plan = _impacts(rig, 1)
    finally:
        rig.close()
    assert impact.timeout_steps == 0
    return impact.peak_penetration


@pytest.mark.parametrize(
    "executor",
    [
        "single_threaded",
        "hot_loop",
        "multi_threaded:1",
        "multi_threaded:2",
        "multi_threaded:4",
        "multi_threaded:8",
    ],
)
def test_same_impact_under_every_executor(impact_rig, reference: float, executor: str) -> None:
    rig = impact_rig(executor, controller=CONTROLLER)
    impacts, plan = _impacts(rig)
    print(
        f"\n{executor}: peaks {[f'{i.peak_penetration * 1e3:.9f}' for i in impacts]} mm, "
        f"wall {[f'{i.wall_time:.2f}' for i in impacts]} s, stalls {[i.stalls for i in impacts]}"
    )
    for impact in impacts:
        assert len(impact.contacts) == 401  # the reset state and 400 steps, each once
        # a stall (a wait past lockstep_timeout, wall clock: a loaded machine) only costs
        # time; no step is ever taken without its command
        assert impact.timeout_steps == 0
        assert impact.peak_penetration == pytest.approx(reference, rel=1e-12, abs=0.0)
    # the contact gate (on_contact) sees the wall one sample late: the first step into the
    # wall is undamped, so the peak lies between the damped-from-the-start prediction and the
    # undamped one
    assert plan.predicted_linear_peak_penetration < reference < 0.668e-3


def test_same_impact_with_every_node_in_its_own_process(
    impact_rig, reference: float, tmp_path
) -> None:
    """Simulator, planner and controller as their executables, one process each (the probe
    in this one): the same peak as the in-process single-threaded run."""
    rig = impact_rig(controller=CONTROLLER, processes=True, log_dir=tmp_path)
    impacts, _ = _impacts(rig)
    print(f"\nseparate processes: wall {[f'{i.wall_time:.2f}' for i in impacts]} s")
    for impact in impacts:
        assert impact.timeout_steps == 0
        assert impact.peak_penetration == pytest.approx(reference, rel=1e-12, abs=0.0)
