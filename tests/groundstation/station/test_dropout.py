"""The dropout policy, pure: a flying vehicle whose body stops being seen holds, then lands."""

from __future__ import annotations

import pytest

from groundstation.station.dropout import DropoutAction, DropoutPolicy, DropoutStage
from groundstation.station.types import StationMode

GOTO, IDLE, LAND = StationMode.GOTO, StationMode.IDLE, StationMode.LAND


def run(policy: DropoutPolicy, mode: StationMode, ages: list[float | None]) -> list[tuple]:
    out = []
    for a in ages:
        s = policy.step("quad1", mode, a)
        out.append((s.stage, s.action, s.stale))
    return out


def test_fresh_then_hold_then_land_once_each() -> None:
    p = DropoutPolicy(hold_after_s=0.1, land_after_s=0.3)
    steps = run(p, GOTO, [0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.35, 0.4])
    stages = [s for s, _, _ in steps]
    assert stages[:3] == [DropoutStage.FRESH] * 3
    assert stages[3:6] == [DropoutStage.HOLDING] * 3
    assert stages[6:] == [DropoutStage.LOST] * 2
    actions = [a for _, a, _ in steps if a is not DropoutAction.NONE]
    assert actions == [DropoutAction.HOLD, DropoutAction.LAND]  # once each, in that order
    assert [st for _, _, st in steps] == [False] * 6 + [True] * 2  # set points stop when lost


def test_seen_again_while_holding_or_landing() -> None:
    p = DropoutPolicy()
    run(p, GOTO, [0.0, 0.25])
    assert p.step("quad1", StationMode.HOLD, 0.0).stage is DropoutStage.FRESH  # back: flies on
    run(p, GOTO, [0.5])
    # after being lost the station lands; a frame back resumes the set points (landing)
    s = p.step("quad1", LAND, 0.0)
    assert s.stage is DropoutStage.FRESH and not s.stale and s.action is DropoutAction.NONE
    # a stale frame between the thresholds does not un-lose it (hysteresis)
    run(p, LAND, [0.5])
    assert p.step("quad1", LAND, 0.25).stale


def test_idle_never_drops_out_and_never_seen_in_flight_is_lost() -> None:
    p = DropoutPolicy()
    assert run(p, IDLE, [None, 5.0]) == [(DropoutStage.FRESH, DropoutAction.NONE, False)] * 2
    (s,) = run(p, GOTO, [None])
    assert s == (DropoutStage.LOST, DropoutAction.LAND, True)


def test_hold_only_from_modes_that_fly_to_somewhere_and_no_land_while_landing() -> None:
    p = DropoutPolicy()
    assert [a for _, a, _ in run(p, StationMode.HOLD, [0.25, 0.4])] == [
        DropoutAction.NONE, DropoutAction.LAND]  # fmt: skip
    q = DropoutPolicy()
    assert [a for _, a, _ in run(q, StationMode.COUPLED, [0.25, 0.4])] == [
        DropoutAction.NONE, DropoutAction.LAND]  # the stack's joint landing  # fmt: skip
    r = DropoutPolicy()
    assert [a for _, a, _ in run(r, LAND, [0.25, 0.4])] == [DropoutAction.NONE] * 2


def test_bad_thresholds() -> None:
    with pytest.raises(ValueError):
        DropoutPolicy(hold_after_s=0.5, land_after_s=0.3)
