"""Gain schedules as data (thesis 3.3.3): named conditions, events, every switch reported."""

from __future__ import annotations

import pytest

from groundstation.control.errors import ControlError
from groundstation.control.pd import PDGains
from groundstation.control.schedule import Advance, GainSchedule, Scheduler, Stage

LOW = PDGains.uniform(1.0, 2.0)
MID = PDGains.uniform(2.0, 2.0)
HIGH = PDGains.uniform(4.0, 3.2)

SCHEDULE = GainSchedule(
    "intercept",
    (
        Stage("launch", LOW, Advance(after_s=3.0)),
        Stage("pursuit", MID, Advance(after_s=1.0, error_below_m=0.1, hold_s=0.5)),
        Stage("dock", HIGH, trim_ki=(3.0, 3.0, 1.5)),
    ),
    restart_on=(("target_maneuver", "launch"),),
)


def test_time_condition_switches_exactly_once_and_reports_it() -> None:
    s = Scheduler(SCHEDULE, t=10.0)
    assert s.gains == LOW
    assert s.update(12.9, error_m=5.0) == []
    msgs = s.update(13.0, error_m=5.0)
    assert msgs == ["gain schedule intercept: launch -> pursuit (3 s in stage)"]
    assert s.stage.name == "pursuit" and s.gains == MID and s.t_entered == 13.0


def test_error_condition_needs_time_in_stage_and_a_held_small_error() -> None:
    s = Scheduler(SCHEDULE, t=0.0)
    s.update(3.0, 1.0)  # -> pursuit at t = 3
    # small error from t = 3.2, but the stage needs 1 s: not before t = 4, and 0.5 s held
    for t, e in [(3.2, 0.05), (3.6, 0.05), (3.9, 0.05)]:
        assert s.update(t, e) == []
    assert s.update(4.0, 0.05)  # 1 s in stage, error held 0.8 s
    assert s.stage.name == "dock"


def test_error_above_threshold_resets_the_hold() -> None:
    s = Scheduler(SCHEDULE, t=0.0)
    s.update(3.0, 1.0)
    s.update(4.0, 0.05)  # held from 4.0
    s.update(4.3, 0.2)  # broken
    assert s.update(4.6, 0.05) == []  # held again only since 4.6
    assert s.update(5.1, 0.05)
    assert s.stage.name == "dock"


def test_last_stage_stays_and_an_event_restarts_the_named_stage() -> None:
    s = Scheduler(SCHEDULE, t=0.0)
    s.update(3.0, 1.0)
    s.update(4.0, 0.0)
    s.update(4.6, 0.0)
    assert s.stage.name == "dock" and s.stage.trim_ki == (3.0, 3.0, 1.5)
    assert s.update(100.0, 0.0) == []
    assert s.notify(100.0, "something else") == []
    msgs = s.notify(101.0, "target_maneuver")
    assert msgs == ["gain schedule intercept: dock -> launch (target_maneuver)"]
    assert s.gains == LOW and s.t_entered == 101.0


def test_fixed_schedule_never_switches() -> None:
    s = Scheduler(GainSchedule.fixed("off", HIGH), 0.0)
    assert s.update(1e6, 0.0) == [] and s.notify(1.0, "target_maneuver") == []
    assert s.gains == HIGH


def test_schedules_are_checked_data() -> None:
    with pytest.raises(ControlError, match="at least one stage"):
        GainSchedule("empty", ())
    with pytest.raises(ControlError, match="names no stage"):
        GainSchedule("bad", (Stage("a", LOW),), restart_on=(("ev", "b"),))
    assert Advance(after_s=2.0, error_below_m=0.1, hold_s=1.0).describe() == (
        "2 s in stage and error < 0.1 m for 1 s"
    )
