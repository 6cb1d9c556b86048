"""The radio UART under a continuous stream (a finding, open): the flight ELF under simavr
takes set points sent with the idle gaps of real pacing whole, but loses bytes from a gapless
stream at the full 19,200 baud ("RX buffer overrun" in simavr's log, from ~500 bytes on).

Not yet known: whether the ELF has interrupt-off stretches past one byte time (520 µs) that
real hardware's 2-byte FIFO would also lose bytes to after ~1 ms, or whether it is simavr's
UART (it raises RXC once per byte time, so a late RX interrupt leaves a byte behind in its
64-byte FIFO until the input pauses). The strict xfail turns red when it is fixed.
"""

from __future__ import annotations

import numpy as np
import pytest

from firmware_emu.hil import Chip
from firmware_emu.hil.build import short_calibration_elf
from groundstation.protocol import v2
from groundstation.protocol.messages import Setpoint, Telemetry
from groundstation.protocol.parser import ground_decoder

pytestmark = pytest.mark.slow  # seconds of simulated flight under simavr

HZ = 16_000_000
STEP = HZ // 200
AT_REST = (0.0, 0.0, 9.80665, 25.0, 0.0, 0.0, 0.0)
N = 100


def _setpoints() -> list[bytes]:
    rng = np.random.default_rng(5)
    return [
        v2.encode(Setpoint(float(rng.uniform(-0.2, 0.2)), 0.0, 0.0, 1200.0, 0.0, seq=k))
        for k in range(N)
    ]


def _good_frames(frames: list[bytes], gap_s: float) -> int:
    """Set points the chip decoded (its telemetry's frames_good) from ``frames`` sent one every
    ``gap_s`` (0: all at once, back to back at the line rate)."""
    chip = Chip(short_calibration_elf())
    dec = ground_decoder()
    last: list[Telemetry] = []

    def fly(seconds: float) -> None:
        end = chip.cycles + int(seconds * HZ)
        while chip.cycles < end:
            last.extend(m for m in dec.feed(chip.step(chip.cycles + STEP, AT_REST)[1])
                        if isinstance(m, Telemetry))  # fmt: skip

    try:
        fly(3.6)  # calibrated (2 s delay, 1 s window)
        before = last[-1].frames_good
        if gap_s == 0.0:
            chip.uart_write(b"".join(frames))
            fly(len(frames) * len(frames[0]) * 10 / 19200)
        else:
            for f in frames:
                chip.uart_write(f)
                fly(gap_s)
        fly(0.3)
        return (last[-1].frames_good - before) % 65536
    finally:
        chip.close()


def test_set_points_with_the_gaps_of_real_pacing_are_all_taken() -> None:
    assert _good_frames(_setpoints(), 0.010) == N  # 100 Hz: 16 bytes take 8.3 ms


@pytest.mark.xfail(strict=True, reason="open finding: a gapless stream loses bytes (docstring)")
def test_a_gapless_stream_at_the_full_line_rate_is_taken_whole() -> None:
    assert _good_frames(_setpoints(), 0.0) == N
