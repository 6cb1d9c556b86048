"""The key never reaches a log or the screen: a signing bridge in front of the runtime's own
core, fed a SETUP_SIGNING carrying a key (what MAVProxy's `signing setup` sends), signed,
unsigned and replayed commands; its audit lines go into a real MCAP file (as the runtime writes
them) and into the real TUI. The file's bytes, its decoded messages and the TUI's rendered text
hold the refusals, and neither the key (hex, bytes, MAVLink's array form) nor the passphrase."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mav

from groundstation.bus import EventRecord
from groundstation.keys import Secret, new_key
from groundstation.mavlink import BridgeSettings, MavlinkBridge, signing_stamp
from groundstation.mcaplog import read_messages
from groundstation.mcaplog.payloads import log_time_ns
from groundstation.mcaplog.writer import LogWriter
from groundstation.runtime.core import StationCore
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.vehicle import VehiclePort
from groundstation.station.config import default_vehicles
from groundstation.tui.app import QuadlinkApp
from groundstation.tui.scripted import ScriptedClient, snapshot, view
from tests.support.tui import screen_text

NOW = signing_stamp(1_800_000_000.0)


def frame(msg: Any, key: Secret | None, stamp: int = NOW) -> Any:
    enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    if key is not None:
        enc.signing.secret_key = key.reveal()
        enc.signing.sign_outgoing = True
        enc.signing.timestamp = stamp
    raw = bytes(msg.pack(enc))
    p = mav.MAVLink(None)
    (m,) = p.parse_buffer(raw)
    return m


def forbidden(key: Secret, passphrase: str) -> list[str]:
    raw = key.reveal()
    return [raw.hex(), raw.hex().upper(), passphrase, raw.decode("latin-1"),
            json.dumps(list(raw))[1:-1], str(list(raw))[1:-1]]  # fmt: skip


def session(tmp_path: Path) -> tuple[list[EventRecord], Path, Secret, str]:
    """A signing bridge's session through the runtime's core and journal into an MCAP."""
    _, kf = new_key("mavlink", tmp_path / "keys")
    assert kf.passphrase is not None
    key = kf.secret
    settings = RuntimeSettings(mavlink=BridgeSettings(signing_key=key))
    assert key.reveal().hex() not in repr(settings)  # settings cross to the runtime process
    cfgs = default_vehicles(1)
    core = StationCore(cfgs, (VehiclePort("quad1", "loop://", "v2"),), settings)
    bridge = MavlinkBridge(["quad1"], settings.mavlink)
    arm = mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    setup = mav.MAVLink_setup_signing_message(1, 1, list(key.reveal()), NOW)
    signed_arm = frame(arm, key, NOW + 5)
    for t, m, src in [
        (0.1, frame(arm, None), "udp 127.0.0.1:40001"),
        (0.2, signed_arm, "udp 127.0.0.1:40000"),
        (0.3, signed_arm, "udp 127.0.0.1:40002"),  # replayed
        (0.4, frame(setup, None), "udp 127.0.0.1:40000"),  # MAVProxy's signing setup
        (0.5, frame(setup, key, NOW + 9), "udp 127.0.0.1:40000"),  # even signed: refused
    ]:
        for req in bridge.on_message(t, m, src, NOW):
            core.handle(t, req)
    for note in bridge.take_notes(2.0):
        core.event(2.0, "info", note)  # as the runtime logs the bridge's notes
    events, _, records = core.drain()
    log = tmp_path / "gs.mcap"
    writer = LogWriter(log, metadata={"mavlink": "udpin:127.0.0.1:14550"})
    for rec in records:
        writer.write(rec.topic, log_time_ns(rec.t), rec.payload)
    writer.close()
    return events, log, key, kf.passphrase


def test_the_log_holds_the_refusals_and_no_key(tmp_path: Path) -> None:
    events, log, key, phrase = session(tmp_path)
    text = "\n".join(e.message for e in events)
    assert text.count("SETUP_SIGNING") == 2 and "refused: unsigned" in text
    assert "refused: replayed" in text and "arm quad1 (client 255:190): asked" in text
    logged = [json.dumps(m.data) for m in read_messages(log)]
    assert any("SETUP_SIGNING" in m for m in logged)  # the lines are there, decoded
    seen = log.read_bytes().decode("latin-1") + "\n".join(logged)
    for s in forbidden(key, phrase):
        assert s not in seen


@pytest.mark.asyncio
async def test_the_tui_shows_the_refusals_and_no_key(tmp_path: Path) -> None:
    events, _, key, phrase = session(tmp_path)
    client = ScriptedClient([snapshot(1.0, view("quad1")), *events])
    app = QuadlinkApp(client)
    async with app.run_test(size=(160, 80)) as pilot:
        for _ in range(100):
            if not client.queue and app.snapshot is not None:
                break
            await pilot.pause(0.05)
        await pilot.pause(0.2)
        shown = screen_text(app)
    assert shown.count("SETUP_SIGNING") == 2 and "replayed" in shown  # the events are shown
    for s in forbidden(key, phrase):
        assert s not in shown
