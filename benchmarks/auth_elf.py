"""Forgeries and replays against the flight ELF under simavr (issue 16): none may be accepted.

The test ELF (2 s calibration) with a radio key in its EEPROM (`Chip.eeprom_write`, as
`avrdude -U eeprom:w` leaves it), calibrated at rest, then fed over its radio UART at the
firmware's baud rate: ``--forged`` forged frames (a third each: random tags on fresh counters,
another key's seal, bit-flipped genuine frames with the CRC fixed: `tests.support.forgery`,
the same as the twin's and the C host build's test), then ``--replays`` genuine frames
(accepted once each), then those replayed in random order. Counted from the chip's own
telemetry (`frames_good`, `frames_bad`: 16-bit on the wire, so summed batch by batch).
Slow: 1,650 s of simulated time for 1.1 x 10^5 frames, minutes of wall; hence a
benchmark, not a CI test (tests/firmware/test_firmware_auth.py runs a short version of it on
every CI run).

    .venv/bin/python benchmarks/auth_elf.py [--forged 100000] [--replays 10000]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from firmware_emu.hil import Chip  # noqa: E402
from firmware_emu.hil.build import short_calibration_elf  # noqa: E402
from groundstation.protocol import auth  # noqa: E402
from groundstation.protocol.messages import CommandAck, Setpoint, Telemetry  # noqa: E402
from groundstation.protocol.parser import ground_decoder  # noqa: E402
from tests.support.forgery import forged  # noqa: E402

KEY = bytes(range(7, 23))
FLOOR = 5000
HZ = 16_000_000
STEP = HZ // 200
AT_REST = (0.0, 0.0, 9.80665, 25.0, 0.0, 0.0, 0.0)
# one frame every 15 ms (24 bytes take 12.5 ms at 19,200 baud): the link's full rate with the
# idle gaps real pacing has (a gapless stream loses frames in the ELF: not yet diagnosed)
GAP_S = 0.015


def setpoints(rng: np.random.Generator, n: int) -> list[Setpoint]:
    return [
        Setpoint(
            float(rng.uniform(-0.3, 0.3)),
            float(rng.uniform(-0.3, 0.3)),
            float(rng.uniform(-3, 3)),
            float(rng.uniform(1100, 1500)),
            float(rng.uniform(-3, 3)),
            seq=k % 256,
        )
        for k in range(n)
    ]


class Vehicle:
    def __init__(self) -> None:
        self.chip = Chip(short_calibration_elf())
        self.chip.eeprom_write(0, auth.eeprom_record(KEY, FLOOR))
        self.dec = ground_decoder()
        self.last: Telemetry | None = None
        self.acks = 0
        self.good = self.bad = 0  # frames_good / frames_bad since the start, unwrapped
        self._seen: tuple[int, int] | None = None

    def fly(self, seconds: float) -> None:
        end = self.chip.cycles + int(seconds * HZ)
        while self.chip.cycles < end:
            for m in self.dec.feed(self.chip.step(self.chip.cycles + STEP, AT_REST)[1]):
                if isinstance(m, Telemetry):
                    self.last = m
                elif isinstance(m, CommandAck):
                    self.acks += 1

    def send(self, frames: list[bytes]) -> None:
        """The frames one every `GAP_S`, the counters read every 1,000 (under their wrap)."""
        for i, f in enumerate(frames):
            self.chip.uart_write(f)
            self.fly(GAP_S)
            if i % 1000 == 999:
                self.counts()
        self.fly(0.3)  # the last telemetry after it

    def counts(self) -> tuple[int, int]:
        """(bad, good) frames since the first call: the telemetry's 16-bit counters, unwrapped
        (a batch is far fewer than 2^16 frames)."""
        assert self.last is not None
        now = (self.last.frames_bad, self.last.frames_good)
        if self._seen is not None:
            self.bad += (now[0] - self._seen[0]) % 65536
            self.good += (now[1] - self._seen[1]) % 65536
        self._seen = now
        return self.bad, self.good


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--forged", type=int, default=100_000)
    ap.add_argument("--replays", type=int, default=10_000)
    a = ap.parse_args()
    rng = np.random.default_rng(2026)
    n = max(a.forged, a.replays)
    sps = setpoints(rng, n)
    enc, other = auth.AuthEncoder(KEY, FLOOR + 1), auth.AuthEncoder(rng.bytes(16), FLOOR + 1)
    real = [enc.encode(sp) for sp in sps]
    wrong = [other.encode(sp) for sp in sps]
    bad, _ = forged(real[: a.forged], wrong[: a.forged], rng)
    # genuine frames with counters above every forged one's (the forged used the real ones')
    enc2 = auth.AuthEncoder(KEY, FLOOR + 1 + n)
    genuine = [enc2.encode(sp) for sp in sps[: a.replays]]
    replays = [genuine[int(i)] for i in rng.integers(0, len(genuine), a.replays)]
    v = Vehicle()
    t0 = time.perf_counter()
    v.fly(3.6)  # calibrated: 2 s delay, 1 s window
    bad0, acc0 = v.counts()
    v.send(bad)
    bad1, acc1 = v.counts()
    v.send(genuine)
    bad2, acc2 = v.counts()
    v.send(replays)
    bad3, acc3 = v.counts()
    # frames_good also counts nothing else here (no commands or heartbeats are sent)
    wall = time.perf_counter() - t0
    sim = v.chip.cycles / HZ
    v.chip.close()
    print(f"flight ELF under simavr, key in EEPROM, {sim:.0f} s simulated in {wall:.0f} s")
    print(f"forged:   {len(bad):>7} sent, {acc1 - acc0} accepted, {bad1 - bad0} counted bad")
    print(f"genuine:  {len(genuine):>7} sent, {acc2 - acc1} accepted")
    print(f"replayed: {len(replays):>7} sent, {acc3 - acc2} accepted, {bad3 - bad2} counted bad")
    ok = acc1 == acc0 and acc3 == acc2 and acc2 - acc1 == len(genuine)
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
