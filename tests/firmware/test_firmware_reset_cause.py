"""Differential: the reset cause in TELEMETRY's flags (bits 3-4), C core against the twin.

- The C encoder (set by ``ql_fw_set_reset_cause``, as setup() does from MCUSR) and the twin
  (``FirmwareConfig.reset_cause``) produce the same bytes for every cause.
- A whole lockstep flight booted after a watchdog reset agrees tick by tick (the lockstep
  compares ``reset_cause`` exactly in every telemetry frame).
- The C decoder takes bits 3-4 and still rejects bits 5-7, exactly as the Python one.
"""

from __future__ import annotations

import fwdiff
import pytest
import qlcore

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.comms import Firmware, FirmwareConfig
from firmware_emu.autopilot.params import autopilot_params_for
from firmware_emu.physics.vehicles import HORC250
from groundstation.protocol import v2
from groundstation.protocol.messages import ResetCause, Telemetry
from groundstation.protocol.parser import GROUND_RECEIVES, ground_decoder
from tests.support.telemetry import telemetry, with_flags

BOOT_US = 1_000_003  # the lockstep's convention: boot ≡ 3 (mod 10 µs), no exact ties


@pytest.mark.parametrize("cause", list(ResetCause))
def test_c_and_twin_encode_the_cause_bit_for_bit(cause: ResetCause) -> None:
    params = autopilot_params_for(HORC250)
    py = Firmware(Autopilot(params, t_boot=BOOT_US / 1e6), FirmwareConfig(reset_cause=cause))
    cc = qlcore.CoreFirmware(params, "v2", BOOT_US, reset_cause=int(cause))
    sent = b""
    for k in range(25):  # telemetry at 10 Hz from boot, a heartbeat each second
        t_us = BOOT_US + 7 + k * 100_000
        b_py, b_c = py.outgoing(t_us / 1e6), cc.outgoing(t_us)
        assert b_py == b_c, f"k={k}: {b_py.hex()} vs {b_c.hex()}"
        sent += b_c
    tlm = [m for m in ground_decoder().feed(sent) if isinstance(m, Telemetry)]
    assert len(tlm) == 25 and {m.reset_cause for m in tlm} == {cause}


def test_a_lockstep_flight_after_a_watchdog_reset_matches_the_twin() -> None:
    rep = fwdiff.run_firmware_scenario(
        fwdiff.Scenario(seed=7, seconds=3.0, reset_cause=int(ResetCause.WATCHDOG))
    )
    assert rep.telemetry == 30 and rep.ticks == 600


def test_the_lockstep_catches_a_cause_set_on_one_side_only() -> None:
    """The comparison is not vacuous: the twin boots power-on, the C side after a brown-out."""
    params = autopilot_params_for(HORC250)
    py = Firmware(Autopilot(params, t_boot=BOOT_US / 1e6), FirmwareConfig())
    cc = qlcore.CoreFirmware(params, "v2", BOOT_US, reset_cause=int(ResetCause.BROWN_OUT))
    rep = fwdiff.Report()
    m_py = list(ground_decoder().feed(py.outgoing((BOOT_US + 7) / 1e6)))
    m_c = list(ground_decoder().feed(cc.outgoing(BOOT_US + 7)))
    with pytest.raises(fwdiff.MismatchError, match="reset_cause"):
        fwdiff._compare_outgoing(0, BOOT_US + 7, m_py, m_c, rep)


def test_an_out_of_range_cause_set_in_c_is_sent_as_power_on() -> None:
    cc = qlcore.CoreFirmware(autopilot_params_for(HORC250), "v2", BOOT_US, reset_cause=7)
    (m, _hb) = ground_decoder().feed(cc.outgoing(BOOT_US + 7))
    assert isinstance(m, Telemetry) and m.reset_cause is ResetCause.POWER_ON


def test_the_c_decoder_agrees_on_every_flags_byte() -> None:
    frame = v2.encode(telemetry(reset_cause=ResetCause.EXTERNAL))
    for flags in range(256):
        data = with_flags(frame, flags)
        py, cc = ground_decoder(), qlcore.CoreV2Decoder(GROUND_RECEIVES)
        got_py, got_c = list(py.feed(data)), list(cc.feed(data))
        assert got_py == got_c, hex(flags)
        assert py.counters == cc.counters, hex(flags)
        assert (len(got_c) == 1) == (flags & 0xE0 == 0), hex(flags)
