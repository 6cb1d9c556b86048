"""A TELEMETRY message and its frame's flags byte, for the reset-cause tests.

Shared by tests/groundstation/protocol/test_protocol_reset_cause.py (the Python codec and the
twin) and tests/firmware/test_firmware_reset_cause.py (the C core against the twin).
"""

from __future__ import annotations

import dataclasses

from groundstation.protocol import v2
from groundstation.protocol.crc import crc16
from groundstation.protocol.messages import Failsafe, Telemetry, VehicleMode

FLAGS_OFFSET = v2.HEADER_LEN + 5  # the flags byte of a TELEMETRY frame


def telemetry(**kw: object) -> Telemetry:
    base = Telemetry(
        t=12.345,
        mode=VehicleMode.DISARMED,
        led_on=True,
        calibration_remaining_s=1.5,
        armed=False,
        failsafe=Failsafe.NONE,
        attitude=(0.1, -0.2, 0.3),
        rates=(0.01, 0.02, -0.03),
        pulses_us=(1000.0, 1000.0, 1000.0, 1000.0),
        loop_rate_hz=200.0,
        frames_good=7,
        frames_bad=1,
        bytes_skipped=2,
        last_seq=None,
        last_seq_t=None,
        seq=9,
    )
    return dataclasses.replace(base, **kw)  # type: ignore[arg-type]


def with_flags(frame: bytes, flags: int) -> bytes:
    """``frame`` with its flags byte replaced and its CRC recomputed (an intact frame)."""
    b = bytearray(frame)
    b[FLAGS_OFFSET] = flags
    body = bytes(b[1:-2])
    return bytes(b[:-2]) + crc16(body).to_bytes(2, "little")
