"""TELEMETRY's reset cause (flags bits 3-4): all four causes round-trip, the bits sit where
PROTOCOL.md says, bits 5-7 are still reserved (a frame with one set is implausible), and the
twin's telemetry carries the cause its FirmwareConfig booted with."""

from __future__ import annotations

import dataclasses

import pytest

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.comms import Firmware, FirmwareConfig
from firmware_emu.autopilot.params import autopilot_params_for
from firmware_emu.physics.vehicles import HORC250
from groundstation.protocol import v2
from groundstation.protocol.crc import crc16
from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.messages import Failsafe, ResetCause, Telemetry, VehicleMode
from groundstation.protocol.parser import ground_decoder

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


def test_the_default_is_power_on_and_leaves_the_old_flags_byte_unchanged() -> None:
    m = telemetry()
    assert m.reset_cause is ResetCause.POWER_ON
    assert v2.encode(m)[FLAGS_OFFSET] == v2.FLAG_LED


@pytest.mark.parametrize("cause", list(ResetCause))
def test_every_cause_round_trips_in_bits_3_and_4(cause: ResetCause) -> None:
    m = telemetry(reset_cause=cause, armed=True, last_seq=5, last_seq_t=12.0)
    frame = v2.encode(m)
    flags = frame[FLAGS_OFFSET]
    assert (flags >> 3) & 0x03 == int(cause) and flags & 0xE0 == 0
    assert flags & 0x07 == v2.FLAG_LED | v2.FLAG_ARMED | v2.FLAG_HAS_SEQ  # untouched
    (out,) = ground_decoder().feed(frame)
    assert isinstance(out, Telemetry)
    assert out.reset_cause is cause
    assert (out.led_on, out.armed, out.last_seq) == (True, True, 5)


def test_the_cause_codes_are_the_documented_ones() -> None:
    assert [(c.name, int(c)) for c in ResetCause] == [
        ("POWER_ON", 0),
        ("EXTERNAL", 1),
        ("BROWN_OUT", 2),
        ("WATCHDOG", 3),
    ]


def test_reserved_flag_bits_5_to_7_are_still_implausible() -> None:
    frame = v2.encode(telemetry())
    for flags in range(256):
        d = ground_decoder()
        got = list(d.feed(with_flags(frame, flags)))
        if flags & 0xE0:
            assert got == [] and d.counters.implausible == 1, hex(flags)
        else:
            (m,) = got
            assert isinstance(m, Telemetry)
            assert m.reset_cause is ResetCause((flags >> 3) & 3), hex(flags)
            assert (m.led_on, m.armed) == (bool(flags & 1), bool(flags & 2))


def test_a_cause_with_no_wire_code_is_refused_by_name() -> None:
    with pytest.raises(ProtocolError, match="reset_cause"):
        v2.encode(telemetry(reset_cause=4))
    with pytest.raises(ProtocolError, match="reset_cause"):
        v2.encode(telemetry(reset_cause="watchdog"))


@pytest.mark.parametrize("cause", list(ResetCause))
def test_the_twin_reports_the_cause_it_booted_with_in_every_frame(cause: ResetCause) -> None:
    ap = Autopilot(autopilot_params_for(HORC250), t_boot=0.0)
    fw = Firmware(ap, FirmwareConfig(reset_cause=cause))
    dec = ground_decoder()
    frames = [m for k in range(60) for m in dec.feed(fw.outgoing(k * 0.05))]
    tlm = [m for m in frames if isinstance(m, Telemetry)]
    assert len(tlm) == 30
    assert {m.reset_cause for m in tlm} == {cause}
