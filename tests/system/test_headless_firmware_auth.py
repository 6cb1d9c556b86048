"""`groundstation --headless F --emulate --firmware ELF --radio-key quad1=KEY`: the flight ELF
under simavr, its radio key written to the chip's EEPROM before boot as `groundstation keys
provision` + avrdude would leave it, flown by the ground station sealing every frame.

An ELF with an erased EEPROM refuses sealed frames (tests/firmware_emu/hil/test_chip.py), so
a flight that arms, flies and lands here is the chip having read its key at boot. The counter
floor in the EEPROM comes from the key's age when the emulator started: the station, started
after, seals above it.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from groundstation.cli.main import main
from groundstation.keys import new_key
from groundstation.mcaplog.reader import read_messages, summary
from groundstation.protocol.auth import radio_key
from tests.support.hil import short_cal_elf

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

FLIGHT = """\
wait ready * timeout=60
arm *
wait armed * timeout=5
goto quad1 0.3 0.0 0.8
wait reached * tol=0.15 for=1 timeout=25
land *
wait landed * timeout=20
wait disarmed * timeout=5
"""


@pytest.mark.timeout(240)
def test_the_flight_elf_with_a_provisioned_key_is_flown_by_sealed_frames(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    key_file, key = new_key("quad1", tmp_path / "keys")
    script = tmp_path / "hop.flight"
    script.write_text(FLIGHT)
    log = tmp_path / "gs.mcap"
    status = main(["--headless", str(script), "--emulate", "--vehicles", "1",
                   "--firmware", str(short_cal_elf()), "--radio-key", f"quad1={key_file}",
                   "--log", str(log)])  # fmt: skip
    out = capsys.readouterr().out
    assert status == 0, out
    assert re.search(r"PASSED \(8/8 steps passed\)", out), out
    emu_log = tmp_path / "gs-emu.mcap"
    assert summary(log).complete and summary(emu_log).complete
    # the radio key went into the chip's EEPROM, never into a log
    rk = radio_key(key.secret, "quad1")
    for path in (log, emu_log):
        data = path.read_bytes()
        assert rk not in data and rk.hex().encode() not in data
    last = list(read_messages(emu_log, ["/quad1/truth/state"]))[-1].data
    assert last["position"]["z"] < 0.05, last["position"]
