"""Provisioning a vehicle's radio key at flash time (groundstation/keys/provision.py and
`groundstation keys provision`): the EEPROM image read back with avr-objcopy, the record the
firmware parses, the floor, and no key on the screen."""

from __future__ import annotations

import shutil
import stat
import subprocess
from pathlib import Path

import pytest

from groundstation.cli.main import main
from groundstation.keys import load_key, new_key
from groundstation.keys.provision import created_unix, eeprom_image, intel_hex, radio_encoder
from groundstation.protocol import auth
from groundstation.protocol.crc import crc16
from groundstation.protocol.messages import Heartbeat


def test_intel_hex_has_checksummed_16_byte_records_and_an_end_record() -> None:
    text = intel_hex(bytes(range(20)), 0x10)
    lines = text.splitlines()
    assert lines[-1] == ":00000001FF" and len(lines) == 3
    for line in lines:
        rec = bytes.fromhex(line[1:])
        assert sum(rec) & 0xFF == 0 and rec[0] == len(rec) - 5
    assert lines[0].startswith(":10001000000102")


def test_the_image_holds_the_vehicles_own_key_and_a_floor_above_older_frames(
    tmp_path: Path,
) -> None:
    _, key = new_key("fleet", tmp_path, now=1_765_000_000.0)
    now = 1_765_000_000.0 + 86_400.0
    rec, floor = eeprom_image(key, "quad1", now)
    assert created_unix(key) == 1_765_000_000.0 and floor == 86_400 * auth.TICK_HZ
    assert rec == auth.eeprom_record(auth.radio_key(key.secret, "quad1"), floor)
    assert rec[4:20] != eeprom_image(key, "quad2", now)[0][4:20]  # per vehicle
    v = auth.Verifier(rec[4:20], floor)
    old = radio_encoder(key, "quad1", now - 60.0)  # a ground run before provisioning
    new = radio_encoder(key, "quad1", now + 1.0)
    assert v.check(old.encode(Heartbeat(1.0, 2, 0))) is auth.TagVerdict.STALE
    assert v.check(new.encode(Heartbeat(1.0, 2, 1))) is auth.TagVerdict.OK


def test_provision_writes_a_0600_image_avr_objcopy_reads_back(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    if shutil.which("avr-objcopy") is None:
        pytest.skip("avr-objcopy (gcc-avr, .ci/apt-firmware.txt) is not installed")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "cfg"))
    assert main(["keys", "new", "quad1"]) == 0
    capsys.readouterr()
    eep = tmp_path / "out" / "quad1.eep"
    assert main(["keys", "provision", "quad1", "--eep", str(eep)]) == 0
    out = capsys.readouterr().out
    assert stat.S_IMODE(eep.stat().st_mode) == 0o600
    assert f"-U eeprom:w:{eep}:i" in out
    binary = tmp_path / "rec.bin"
    subprocess.run(["avr-objcopy", "-I", "ihex", "-O", "binary", str(eep), str(binary)],
                   check=True)  # fmt: skip
    rec = binary.read_bytes()
    key = load_key(tmp_path / "cfg" / "quadlink" / "keys" / "quad1.key")
    radio = auth.radio_key(key.secret, "quad1")
    assert len(rec) == 26 and rec[:4] == b"QLA1" and rec[4:20] == radio
    assert int.from_bytes(rec[24:], "little") == crc16(rec[:24])
    assert radio.hex() not in out and key.secret.reveal().hex() not in out
    assert main(["keys", "provision", "quad1"]) == 0  # no --eep: the make and avrdude steps
    steps = capsys.readouterr().out
    assert "make -C firmware eeprom KEY=" in steps and "VEHICLE=quad1" in steps
