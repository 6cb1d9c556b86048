"""TELEMETRY's reset cause (flags bits 3-4): all four causes round-trip, the bits sit where
PROTOCOL.md says, bits 5-7 are still reserved (a frame with one set is implausible), and the
twin's telemetry carries the cause its FirmwareConfig booted with."""

from __future__ import annotations

import pytest

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.comms import Firmware, FirmwareConfig
from firmware_emu.autopilot.params import autopilot_params_for
from firmware_emu.physics.vehicles import HORC250
from groundstation.protocol import v2
from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.messages import ResetCause, Telemetry
from groundstation.protocol.parser import ground_decoder
from tests.support.telemetry import FLAGS_OFFSET, telemetry, with_flags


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
