"""The realtime mode's wall-clock schedule, on given instants (no ROS, no clock)."""

from __future__ import annotations

import pytest

from impact_sim.realtime_schedule import MAX_CATCH_UP_STEPS, RealtimeSchedule

PERIOD = 1e-3
START = 100.0


def test_on_time_ticks_run_one_step_each_none_late() -> None:
    schedule = RealtimeSchedule(PERIOD, START)
    for k in range(1, 50):
        assert schedule.tick(START + (k + 0.01) * PERIOD) == (0, [False])
    assert schedule.scheduled == 49
    # a second tick within the same period runs nothing
    assert schedule.tick(START + 49.5 * PERIOD) == (0, [])


def test_a_late_tick_catches_up_and_counts_the_late_steps() -> None:
    schedule = RealtimeSchedule(PERIOD, START)
    # at 5.5 periods steps 1..5 are due (at 1..5 periods); steps due over a period ago are late
    skipped, late = schedule.tick(START + 5.5 * PERIOD)
    assert skipped == 0
    assert late == [True, True, True, True, False]
    assert schedule.scheduled == 5


def test_far_behind_the_schedule_slips() -> None:
    schedule = RealtimeSchedule(PERIOD, START, max_catch_up=20)
    skipped, late = schedule.tick(START + 100.2 * PERIOD)
    assert skipped == 80  # steps 1..80 are lost
    assert len(late) == 20  # steps 81..100 run; all but the last are over a period late
    assert late == [True] * 19 + [False]
    assert schedule.scheduled == 100
    assert RealtimeSchedule(PERIOD, START).max_catch_up == MAX_CATCH_UP_STEPS


def test_a_reset_uses_a_slot() -> None:
    schedule = RealtimeSchedule(PERIOD, START)
    schedule.use_slot()
    assert schedule.tick(START + 3.2 * PERIOD) == (0, [True, False])


def test_achieved_rate_is_reported_once_per_window() -> None:
    schedule = RealtimeSchedule(PERIOD, START)
    schedule.tick(START + 400.5 * PERIOD)  # 20 run, 380 skipped: both taken from the schedule
    assert schedule.achieved_rate(START + 0.5, report_period=1.0) is None
    for k in range(401, 1001):
        schedule.tick(START + k * PERIOD + 1e-6)
    assert schedule.achieved_rate(START + 1.0, report_period=1.0) == pytest.approx(1000.0)
    assert schedule.achieved_rate(START + 1.5, report_period=1.0) is None


@pytest.mark.parametrize(("period", "catch_up"), [(0.0, 5), (-1e-3, 5), (1e-3, 0)])
def test_bad_settings_are_refused(period: float, catch_up: int) -> None:
    with pytest.raises(ValueError):
        RealtimeSchedule(period, START, max_catch_up=catch_up)
