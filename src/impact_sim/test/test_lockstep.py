"""impact_sim.lockstep: which command steps the simulation, when it pauses, what is a stall."""

from __future__ import annotations

import math

import pytest

from impact_sim.lockstep import LockstepRun, steps_for

NS = 1_000_000  # 1 ms steps


def test_steps_for_each_way_of_asking() -> None:
    assert steps_for(NS, 7) == 7  # all zero: pause now
    assert steps_for(NS, 7, steps=5) == 12
    assert steps_for(NS, 7, duration=0.0049) == 12  # nearest step
    assert steps_for(NS, 7, duration=1e-9) == 8  # at least one
    assert steps_for(NS, 7, until=0.0101) == 11  # rounded up to a step
    assert steps_for(NS, 7, until=0.003) == 7  # in the past: pause now
    for bad in ({"steps": 1, "duration": 1.0}, {"duration": -1.0}, {"until": math.nan}):
        with pytest.raises(ValueError):
            steps_for(NS, 0, **bad)
    with pytest.raises(ValueError, match="at most one"):
        steps_for(NS, 0, duration=1.0, until=2.0)


def test_the_first_command_of_a_state_steps_it_and_only_while_running() -> None:
    run: LockstepRun[str] = LockstepRun(stall_timeout=1.0)
    run.new_state(0, now=0.0)
    run.offer("first")
    assert run.take(0) is None  # paused at start: kept, not taken
    run.offer("second")  # a later answer to the same state changes nothing
    run.run_until(2, step=0, now=0.0)
    assert run.take(0) == "first"
    assert run.take(0) is None  # taken once
    run.new_state(1, now=0.0)
    run.offer("third")
    assert not run.paused(1) and run.take(1) == "third"
    run.new_state(2, now=0.0)
    assert run.paused(2)
    run.offer("fourth")
    assert run.take(2) is None  # paused: kept for the next run
    run.run_until(3, step=2, now=0.0)
    assert run.take(2) == "fourth"


def test_a_stall_is_a_running_wait_past_the_timeout_counted_once_per_state() -> None:
    run: LockstepRun[str] = LockstepRun(stall_timeout=1.0)
    run.new_state(0, now=0.0)
    assert run.stalled(now=5.0) is None  # paused is not a stall
    run.run_until(10, step=0, now=10.0)
    assert run.stalled(now=10.5) is None
    assert run.stalled(now=11.5) == pytest.approx(1.5)
    assert run.stalled(now=11.9) is None  # reported; again at twice the wait
    assert run.stalled(now=12.1) == pytest.approx(2.1)
    assert run.stalled(now=13.9) is None and run.stalled(now=14.1) is not None
    assert run.stalls == 1
    run.offer("late")
    assert run.stalled(now=20.0) is None  # the command is here: no stall
    assert run.take(0) == "late"
    run.new_state(1, now=20.0)
    assert run.stalled(now=21.5) is not None and run.stalls == 2


def test_a_run_never_pauses_past_the_latest_stamp() -> None:
    """builtin_interfaces/Time holds 2^31 - 1 s + 999 999 999 ns: the last 1 ms step is
    2 147 483 647 999; one more, or any float that would overflow an int, is refused."""
    last = (2**31 * 1_000_000_000 - 1) // NS
    assert last == 2_147_483_647_999
    assert steps_for(NS, 0, steps=last) == last
    assert steps_for(NS, 7, steps=last - 7) == last
    assert steps_for(NS, 0, until=2_147_483_647.999) == last
    assert steps_for(NS, 0, steps=2**32) == 2**32  # 49.7 days of 1 ms steps: a run like any
    for bad in (
        {"steps": last + 1},
        {"steps": 2**64 - 1},
        {"steps": 2**63},
        {"duration": 1e308},
        {"duration": 1.7976931348623157e308},
        {"until": 1e308},
        {"until": 2_147_483_648.0},
        {"duration": 2_147_483_647.9995},  # rounds to the step after the last
    ):
        with pytest.raises(ValueError, match="past the latest sim time a stamp holds"):
            steps_for(NS, 0, **bad)
    with pytest.raises(ValueError, match="past the latest"):
        steps_for(NS, last, steps=1)


def test_the_smallest_and_signed_zero_values_are_runs_like_any() -> None:
    assert steps_for(NS, 7, duration=5e-324) == 8  # any positive duration: at least one step
    assert steps_for(NS, 7, duration=-0.0) == 7  # -0.0 is 0: pause now
    assert steps_for(NS, 7, until=-0.0) == 7
    assert steps_for(NS, 7, until=5e-324) == 7  # 0 ns, before now: pause now
    for bad in ({"duration": -5e-324}, {"until": -1e308}, {"duration": math.inf}):
        with pytest.raises(ValueError, match="finite and >= 0"):
            steps_for(NS, 0, **bad)
