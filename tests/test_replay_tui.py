"""`groundstation replay`: the TUI on a ReplayClient shows what the logs hold at given times."""

from __future__ import annotations

from pathlib import Path

import pytest

from groundstation.mcaplog import LogWriter, pose_in_frame, vehicle_state
from groundstation.replay import ReplayClient, Timeline
from groundstation.tui.app import QuadlinkApp


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _logs(tmp: Path) -> list[Path]:
    """An emulator log (truth) and a ground-station log (station, setpoint, events)."""
    emu, gs = tmp / "emu.mcap", tmp / "gs.mcap"
    with LogWriter(emu) as w:
        for k in range(1001):  # 10 s at 100 Hz: z = 0.1 t
            t = k / 100
            tn = round(t * 1e9)
            st = vehicle_state(
                t, (0.5, -0.25, 0.1 * t), (0, 0, 0.1), (0, 0, 0), (0, 0, 0), [0.0] * 4
            )
            w.write("/quad1/truth/state", tn, st)
            w.write("/quad1/truth/pose", tn, pose_in_frame(tn, (0.5, -0.25, 0.1 * t), 0, 0, 0))
    with LogWriter(gs) as w:
        for k in range(201):
            t = k / 20
            xyz = {"x": 0.0, "y": 0.0, "z": 1.5 if t >= 4.0 else 0.0}
            mode = "goto" if t >= 4 else "idle"
            rec = {"t": t, "mode": mode, "position_estimate": xyz, "velocity_estimate": xyz,
                   "position_setpoint": xyz, "sent": True}  # fmt: skip
            w.write("/quad1/station", round(t * 1e9), rec)
        w.event(round(4e9), "quad1: mode goto")
        w.event(round(7e9), "quad1: failsafe LEVEL_DESCEND", level=3)
    return [emu, gs]


def test_timeline_merges_files_and_folds_state(tmp_path: Path) -> None:
    tl = Timeline.from_files(_logs(tmp_path))
    assert tl.vehicles == ["quad1"] and tl.t_end == pytest.approx(10.0)
    v = tl.snapshot(3.0).vehicles[0]
    assert v.position == pytest.approx((0.5, -0.25, 0.3)) and v.station_mode == "idle"
    v = tl.snapshot(6.0).vehicles[0]
    assert v.position_sp == (0.0, 0.0, 1.5) and v.station_mode == "goto"
    assert tl.snapshot(2.0).vehicles[0].position == pytest.approx((0.5, -0.25, 0.2))  # back


def test_replay_clock_speed_pause_seek_and_events(tmp_path: Path) -> None:
    clock = FakeClock()
    c = ReplayClient(Timeline.from_files(_logs(tmp_path)), clock)
    c.set_speed(100.0)
    assert c.speed == 50.0
    clock.t += 0.1
    items = c.poll()
    assert items[-1].t == pytest.approx(5.0)  # type: ignore[union-attr]
    assert [e.message for e in items[:-1]] == ["quad1: mode goto"]  # type: ignore[union-attr]
    c.play(False)
    clock.t += 1.0
    assert c.poll()[-1].t == pytest.approx(5.0)  # type: ignore[union-attr]
    assert c.next_event()
    items = c.poll()
    assert items[0].level == "warning" and items[-1].t == pytest.approx(7.0)  # type: ignore[union-attr]
    c.seek(1.0)
    assert c.poll()[-1].vehicles[0].position[2] == pytest.approx(0.1)  # type: ignore[union-attr,index]


@pytest.mark.asyncio
async def test_tui_panels_show_the_logged_values_at_given_times(tmp_path: Path) -> None:
    clock = FakeClock()
    client = ReplayClient(Timeline.from_files(_logs(tmp_path)), clock)
    client.play(False)
    app = QuadlinkApp(client, title="replay")
    async with app.run_test(size=(120, 40)) as pilot:
        for t, z in ((2.5, "0.25"), (8.0, "0.80")):
            client.seek(t)
            await pilot.pause(0.3)
            snap = app.snapshot
            assert snap is not None and snap.t == pytest.approx(t)
            text = "\n".join(s.text for s in app.screen._compositor.render_strips())
            assert z in text, (t, text)
            assert "0.50" in text and "-0.25" in text
        assert "goto" in text
