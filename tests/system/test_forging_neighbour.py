"""A vehicle with authenticated frames on, flown over ptys in real time while a "neighbour" on
the same channel writes forged frames into its port: the flight goes on undisturbed, the forged
frames are counted and none is acted on (issue 16). The neighbour takes a share of the
channel's airtime; one that fills it jams the link, which no MAC prevents.

The real emulator (`firmware-emu serve --radio-key quad1=KEY`, the firmware twin taking sealed
frames only) and the real runtime (its `AuthEncoder` from the same key file) with a flight
script; the neighbour opens the vehicle's pty as the station does and, 40 frames a second, writes a
plain (unsealed) KILL, set points and ARM/DISARM sealed under another key, genuine-key frames
with a counter long used (replays), and sealed frames with random tags. Every wait has its own
bound.
"""

from __future__ import annotations

import os
import random
import threading
import time
from dataclasses import replace
from pathlib import Path

import pytest

from groundstation.headless.run import run_script
from groundstation.headless.script import parse_script
from groundstation.keys import new_key
from groundstation.mcaplog.reader import read_messages
from groundstation.protocol import v2
from groundstation.protocol.auth import AuthEncoder, radio_key
from groundstation.protocol.messages import Command, CommandKind, Setpoint
from groundstation.runtime.emulator import Emulator, EmulatorOptions
from groundstation.runtime.process import RuntimeProcess

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

FLIGHT = """
wait ready quad1 timeout=30
arm quad1
wait armed quad1 timeout=3
goto quad1 0 0 1
wait reached quad1 tol=0.15 for=1 timeout=20
goto quad1 0.6 0 1
wait reached quad1 tol=0.15 for=1 timeout=20
land quad1
wait landed quad1 timeout=15
"""


class Neighbour:
    """Writes forged frames into the vehicle's port until stopped; counts what it wrote."""

    def __init__(self, port: str, genuine: bytes, other: bytes) -> None:
        self.port = port
        self.rng = random.Random(16)
        self.replay = AuthEncoder(genuine, start=1)  # the right key, counters long used
        self.wrong = AuthEncoder(other, start=10**9)  # another key, fresh counters
        self.stop = threading.Event()
        self.written = 0
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _frame(self, k: int) -> bytes:
        """The k-th forgery: the kinds in turn."""
        wild = Setpoint(0.5, -0.5, 1.0, 1900.0, 0.0, k & 0xFF)  # 29 deg, near full thrust
        kill = Command(CommandKind.KILL, seq=k & 0xFF)
        arm = Command(CommandKind.DISARM if k % 2 else CommandKind.ARM, seq=k & 0xFF)
        kind = k % 6
        if kind == 0:
            return v2.encode(kill)  # not sealed at all
        if kind == 1:
            return self.wrong.encode(wild)
        if kind == 2:
            return self.wrong.encode(arm)
        if kind == 3:
            return self.replay.encode(kill)
        if kind == 4:
            return self.replay.encode(wild)
        sealed = bytearray(self.wrong.encode(wild))
        sealed[-6:-2] = self.rng.randbytes(4)  # a random tag (its CRC no longer matches)
        return bytes(sealed)

    def _run(self) -> None:
        fd = os.open(self.port, os.O_WRONLY | os.O_NOCTTY)
        try:
            k = 0
            while not self.stop.is_set():  # 2 frames per 50 ms: ~40 % of the 1,920 B/s
                os.write(fd, self._frame(k) + self._frame(k + 1))
                k += 2
                self.written += 2
                self.stop.wait(0.05)
        finally:
            os.close(fd)


@pytest.mark.timeout(180)
def test_a_sealed_vehicle_flies_on_while_a_neighbour_forges(tmp_path: Path) -> None:
    key_file, key = new_key("quad1", tmp_path / "keys")
    _, other = new_key("mallory", tmp_path / "keys")
    emu_log, gs_log = tmp_path / "emu.mcap", tmp_path / "gs.mcap"
    emu = Emulator(EmulatorOptions(vehicles=1, calibration_s=1.0, log=emu_log,
                                   radio_keys={"quad1": str(key_file)}))  # fmt: skip
    emu.start(timeout=60.0)
    opts = emu.runtime_options(gs_log)
    opts = replace(opts, links=tuple(replace(lk, radio_key=str(key_file)) for lk in opts.links))
    client = RuntimeProcess(opts)
    lines: list[str] = []
    nb = Neighbour(emu.ptys["quad1"], radio_key(key.secret, "quad1"),
                   radio_key(other.secret, "quad1"))  # fmt: skip
    try:
        nb.thread.start()
        t0 = time.monotonic()
        res = run_script(parse_script(FLIGHT, "forged"), client, emu, out=lines.append)
        flown_s = time.monotonic() - t0
        nb.stop.set()
        nb.thread.join(timeout=5)
        client.stop()
    finally:
        nb.stop.set()
        client.stop()
        emu.close()
    text = "\n".join(lines)
    assert res.ok, text
    assert "KILL" not in text and "failsafe MOTORS_OFF" not in text, text
    print(f"\nflew in {flown_s:.1f} s while the neighbour wrote {nb.written} forged frames")
    assert nb.written > 400
    # the vehicle's parser: every forged frame counted and dropped (by its tag, its counter,
    # or, where the neighbour's bytes cut into the station's, its CRC)
    link = [m.data for m in read_messages(emu_log, ["/quad1/link"])][-1]
    c = link["parser"]
    refused = c["auth_missing"] + c["auth_bad"] + c["auth_stale"]
    print(f"vehicle parser: {c}")
    assert c["auth_missing"] > 0 and c["auth_bad"] > 0 and c["auth_stale"] > 0
    assert refused + c["bad_crc"] + c["bytes_skipped"] // 8 >= 0.9 * nb.written
    # none acted on: the vehicle never tilted like the forged set points ask (29 deg), it was
    # never killed or disarmed in flight, and its accepted set points are the station's
    tilt = 0.0
    for m in read_messages(emu_log, ["/quad1/truth/state"]):
        e = m.data["euler"]
        tilt = max(tilt, abs(e["roll"]), abs(e["pitch"]))
    assert tilt < 0.35, tilt  # rad (20 deg); the forged set points ask for 0.5 and -0.5
    armed = [m.data["armed"] for m in read_messages(gs_log, ["/quad1/autopilot"])]
    first, last = armed.index(True), len(armed) - 1 - armed[::-1].index(True)
    assert all(armed[first : last + 1]), "disarmed mid-flight"
