"""`groundstation replay`: the TUI on a ReplayClient shows what the logs hold at given times."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import pytest

from groundstation.mcaplog.payloads import pose_in_frame, vehicle_state
from groundstation.mcaplog.writer import LogWriter
from groundstation.replay.client import ReplayClient, Timeline
from groundstation.tui.app import QuadlinkApp
from groundstation.tui.widgets.vehicle_panel import flight_text, truth_text
from tests.support.clock import FakeClock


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
    clock = FakeClock(100.0)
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
    clock = FakeClock(100.0)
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


# ---------------------------------------------------------------- estimate against truth
DELAY_S = 0.060  # the station's estimates: the truth this late
EMU_AHEAD_S = 0.5  # the emulator's clock started this much before the station's


def _truth_xyz(t: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Position [m] and velocity [m/s] of a vehicle circling at 1 m, 0.25 Hz."""
    w = 2 * math.pi * 0.25
    p = (0.6 * math.cos(w * t), 0.6 * math.sin(w * t), 1.0)
    return p, (-0.6 * w * math.sin(w * t), 0.6 * w * math.cos(w * t), 0.0)


def _delayed_logs(tmp: Path) -> list[Path]:
    """An emulator log (truth at 100 Hz on its own clock, EMU_AHEAD_S ahead) and a station
    log: the motion capture it received (the truth, stamped on its clock) and its estimates,
    the truth DELAY_S late, at 20 Hz."""
    emu, gs = tmp / "emu.mcap", tmp / "gs.mcap"
    with LogWriter(emu) as w:
        for k in range(1101):  # station clock −0.5 … 10.5 s
            t_emu = k / 100
            p, v = _truth_xyz(t_emu - EMU_AHEAD_S)
            w.write("/quad1/truth/state", round(t_emu * 1e9),
                    vehicle_state(t_emu, p, v, (0, 0, 0), (0, 0, 0), [0.0] * 4))  # fmt: skip
    with LogWriter(gs) as w:
        for k in range(1000):
            t = 0.004 + k / 100
            ns = round(t * 1e9)
            w.write("/quad1/mocap/pose", ns + 300_000, pose_in_frame(ns, _truth_xyz(t)[0], 0, 0, 0))
        for k in range(200):
            t = 0.02 + k / 20
            p, v = _truth_xyz(t - DELAY_S)
            xyz = dict(zip("xyz", p, strict=True))
            rec = {"t": t, "mode": "goto", "position_estimate": xyz,
                   "velocity_estimate": dict(zip("xyz", v, strict=True)),
                   "position_setpoint": {"x": 0.0, "y": 0.0, "z": 1.0}, "sent": True}  # fmt: skip
            w.write("/quad1/station", round(t * 1e9), rec)
    return [emu, gs]


def test_replay_compares_the_estimate_with_the_truth(tmp_path: Path) -> None:
    tl = Timeline.from_files(_delayed_logs(tmp_path))
    assert tl.tracks["quad1"].clock_offset_s == pytest.approx(-EMU_AHEAD_S, abs=1e-3)
    c = tl.snapshot(6.0).vehicles[0].truth_check
    assert c is not None and c.window_s == 2.0
    assert c.lag_s == pytest.approx(DELAY_S, abs=0.002)
    assert c.velocity_lag_s == pytest.approx(DELAY_S, abs=0.002)
    assert c.rms_position_m is not None and c.rms_position_m < 1e-3
    # at the newest estimate (t = 5.97 s) the estimate is where the truth was 60 ms before
    p_then, v_then = _truth_xyz(5.97 - DELAY_S)
    p_now, v_now = _truth_xyz(5.97)
    assert c.position_error_m is not None and c.velocity_error_m_s is not None
    assert c.position_error_m == pytest.approx(math.dist(p_then, p_now), abs=1e-3)
    assert c.velocity_error_m_s == pytest.approx(math.dist(v_then, v_now), abs=1e-3)
    assert c.position_error_m > 0.05  # 0.94 m/s × 60 ms: not a trivially small number
    # the station log alone: no truth, no check (the live view's None)
    alone = Timeline.from_files(_delayed_logs(tmp_path)[1:])
    assert alone.snapshot(6.0).vehicles[0].truth_check is None


def test_flight_text_has_the_truth_line_only_with_a_check(tmp_path: Path) -> None:
    v = Timeline.from_files(_delayed_logs(tmp_path)).snapshot(6.0).vehicles[0]
    line = [ln for ln in flight_text(v).plain.splitlines() if "est−truth" in ln]
    lag = r"(59\.\d|60\.\d)"  # 60 ms, as displayed
    assert len(line) == 1 and re.search(rf"lag p {lag} v {lag} ms$", line[0]), line
    assert "est−truth" not in flight_text(replace(v, truth_check=None)).plain
    assert v.truth_check is not None
    still = replace(v.truth_check, lag_s=None)
    assert re.search(r"lag p — v 6\d\.\d ms", truth_text(still).plain)


@pytest.mark.asyncio
async def test_tui_shows_the_estimate_against_the_truth(tmp_path: Path) -> None:
    client = ReplayClient(Timeline.from_files(_delayed_logs(tmp_path)), FakeClock(100.0))
    client.play(False)
    app = QuadlinkApp(client, title="replay")
    async with app.run_test(size=(120, 40)) as pilot:
        client.seek(6.0)
        line = ""
        for _ in range(100):  # until the panel draws the snapshot at 6 s
            text = "\n".join(s.text for s in app.screen._compositor.render_strips())
            found = re.search(r"est−truth +(\d+\.\d) mm +(\d\.\d+) m/s +lag p (\d+\.\d) v", text)
            snap = app.snapshot
            if found and snap is not None and snap.t == pytest.approx(6.0):
                line = found.group(0)
                break
            await pilot.pause(0.05)
        assert line, text
        mm, m_s, lag_ms = (float(x) for x in found.groups())  # type: ignore[union-attr]
        c = snap.vehicles[0].truth_check  # type: ignore[union-attr]
        assert c is not None and c.position_error_m is not None
        assert mm == pytest.approx(c.position_error_m * 1e3, abs=0.06)
        assert lag_ms == pytest.approx(DELAY_S * 1e3, abs=2.0)
        assert m_s == pytest.approx(c.velocity_error_m_s, abs=6e-4)


def test_log_info_with_the_truth_prints_the_lag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from groundstation.cli.main import main

    emu, gs = _delayed_logs(tmp_path)
    assert main(["log", "info", str(gs), "--truth", str(emu)]) == 0
    out = capsys.readouterr().out
    found = re.search(r"quad1: position lag (\d+\.\d) ms.*velocity lag (\d+\.\d) ms", out)
    assert found, out
    assert float(found.group(1)) == pytest.approx(DELAY_S * 1e3, abs=2.0)
    assert float(found.group(2)) == pytest.approx(DELAY_S * 1e3, abs=2.0)
    assert "clock offset -0.500" in out
