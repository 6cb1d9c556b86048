"""The TUI's replay controls under Pilot: a ReplayClient on a small synthetic log (fake clock).

Play/pause, speed within 0.1–50×, seek ±10 s / ±1 s (the panels show what the log holds at
the new time), `n` to the next event, and live-only actions refused in replay.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from textual.pilot import Pilot

from groundstation.bus import SetTarget
from groundstation.mcaplog.payloads import vehicle_state
from groundstation.mcaplog.writer import LogWriter
from groundstation.replay.client import ReplayClient, Timeline
from groundstation.tui.app import QuadlinkApp
from groundstation.tui.replay.controls import ReplayControls
from tests.support.clock import FakeClock

pytestmark = [pytest.mark.asyncio, pytest.mark.slow]  # one replay driven key by key (~11 s)
SIZE = (140, 40)


def _log(tmp: Path) -> Path:
    """20 s: truth z = 0.1 t (20 Hz); station idle, goto from 4 s; three events."""
    path = tmp / "run.mcap"
    with LogWriter(path) as w:
        for k in range(401):
            t = k / 20
            tn = round(t * 1e9)
            st = vehicle_state(
                t, (0.5, -0.25, 0.1 * t), (0, 0, 0.1), (0, 0, 0), (0, 0, 0), [0.0] * 4
            )
            w.write("/quad1/truth/state", tn, st)
            xyz = {"x": 0.0, "y": 0.0, "z": 1.5 if t >= 4.0 else 0.0}
            rec = {"t": t, "mode": "goto" if t >= 4 else "idle", "position_estimate": xyz,
                   "velocity_estimate": xyz, "position_setpoint": xyz, "sent": True}  # fmt: skip
            w.write("/quad1/station", tn, rec)
        w.event(round(4e9), "quad1: mode goto")
        w.event(round(7e9), "quad1: failsafe LEVEL_DESCEND", level=3)
        w.event(round(15e9), "coupling: quad2 in quad1's downwash")
    return path


def text(app: QuadlinkApp) -> str:
    return "\n".join(s.text for s in app.screen._compositor.render_strips())


def bar(app: QuadlinkApp) -> str:
    assert app.replay_bar is not None
    return app.replay_bar.plain


async def at(pilot: Pilot[None], t: float) -> str:
    """Wait for the app's snapshot to reach replay time t, then for the redraw."""
    app = pilot.app
    assert isinstance(app, QuadlinkApp)
    for _ in range(40):
        if app.snapshot is not None and app.snapshot.t == pytest.approx(t):
            break
        await pilot.pause(0.05)
    await pilot.pause(0.1)
    assert app.snapshot is not None and app.snapshot.t == pytest.approx(t)
    return text(app)


async def test_replay_keys_drive_the_replay_and_live_actions_are_refused(tmp_path: Path) -> None:
    client = ReplayClient(Timeline.from_files([_log(tmp_path)]), FakeClock(100.0))
    assert isinstance(client, ReplayControls)
    client.play(False)  # the fake clock never moves: time changes only by the keys
    app = QuadlinkApp(client, title="replay")
    async with app.run_test(size=SIZE) as pilot:
        screen = await at(pilot, 0.0)
        footer = screen.splitlines()[-1]
        for label in ("space Play/pause", "< Slower", "> Faster", "n Next event", "? Help"):
            assert label in footer, footer
        assert "Arm" not in footer and "KILL" not in footer  # live-only: hidden
        assert "PAUSED" in bar(app) and "0.0 / 20.0 s" in bar(app)
        assert "next event quad1: mode goto @ 4.0 s" in bar(app)

        # play / pause
        await pilot.press("space")
        assert client.playing and "PLAYING" in bar(app)
        await pilot.press("space")
        assert not client.playing and "PAUSED" in bar(app)

        # speed: ×2 / ÷2, clamped to 0.1–50
        await pilot.press("greater_than_sign")
        assert client.speed == 2.0 and "speed 2×" in bar(app)
        await pilot.press(*["greater_than_sign"] * 6)
        assert client.speed == 50.0 and "speed 50×" in bar(app)
        await pilot.press(*["less_than_sign"] * 12)
        assert client.speed == pytest.approx(0.1) and "speed 0.1×" in bar(app)

        # seek: . +10 s, shift+right +1 s, , −10 s; panels show the log at that time
        await pilot.press("full_stop")
        screen = await at(pilot, 10.0)
        assert "10.0 / 20.0 s" in bar(app) and "1.00" in screen and "goto" in screen
        await pilot.press("shift+right")
        screen = await at(pilot, 11.0)
        assert "1.10" in screen
        await pilot.press("comma")
        screen = await at(pilot, 1.0)
        assert "0.10" in screen and "idle" in screen
        assert "next event quad1: mode goto @ 4.0 s" in bar(app)
        await pilot.press("comma")  # clamped at the start
        await at(pilot, 0.0)

        # n: next event, logged as it is passed; the bar names the one after
        await pilot.press("n")
        screen = await at(pilot, 4.0)
        assert "0.40" in screen and "goto" in screen
        assert "next event quad1: failsafe LEVEL_DESCEND @ 7.0 s" in bar(app)
        await pilot.press("n")
        await at(pilot, 7.0)
        assert any("failsafe LEVEL_DESCEND" in ln for ln in app.event_log.lines_plain)
        assert "next event coupling: quad2 in quad1's downwash @ 15.0 s" in bar(app)
        await pilot.press("n", "n")  # the last event, then none left
        await at(pilot, 15.0)
        assert "next event none" in bar(app)
        assert "no further event" in app.event_log.lines_plain[-1]

        # live-only actions: refused with a reason, nothing reaches the client
        await pilot.press("a", "ctrl+k", "k", "plus", "u", "x")
        app.send(SetTarget("quad1", (0.0, 0.0, 1.0), 0.0))  # as the Enter / button paths do
        await pilot.pause(0.1)
        refused = [ln for ln in app.event_log.lines_plain if "REFUSED" in ln]
        assert len(refused) == 7, refused
        assert all("replay: logs cannot be commanded" in ln for ln in refused)
        assert "REFUSED arm" in refused[0] and "REFUSED kill" in refused[1]
        assert "REFUSED set point quad1" in refused[-1]
        assert client._replies == [] and not app.query_one("#kill").display

        # the help screen lists the replay keys with their ids
        await pilot.press("question_mark")
        help_text = text(app)
        for bid in ("replay-play-pause", "replay-faster", "replay-back", "replay-next-event"):
            assert f" {bid} " in help_text
        assert "live only, refused in replay" in help_text
        await pilot.press("escape")
        assert app.screen.id != "help"
