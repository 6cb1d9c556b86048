"""Authenticated v2 frames: the C core (core/mac.cpp, core/auth.cpp, the decoder and comms)
against the twin (groundstation/protocol/auth.py, firmware_emu/autopilot/comms.py).

- the MACs: C Chaskey against its reference vectors and the Python one; C SipHash-2-4 against
  the paper's vector and the `siphash24` package;
- the frames: C and Python seal byte for byte; the decoders agree on every message, counter
  and accept/reject decision for fuzzed authenticated streams (tests/support/corruption.py's
  classes, duplicates and reorderings, so replays too) and for byte soup;
- the issue's figure: of 10^5 forged frames and 10^4 replays, 0 accepted, twin and C;
- keys from the EEPROM record; a vehicle hearing only forged frames goes to failsafe at the
  same ticks as one hearing nothing, twin and C;
- on the AVR: the cycle budget with every frame checked (`make cycles-auth`), and the flight
  ELF under simavr with a key in its EEPROM section taking only fresh authenticated commands.
"""

from __future__ import annotations

import re
import shutil
import struct
import subprocess
from dataclasses import replace
from pathlib import Path

import fwdiff
import numpy as np
import pytest
import qlcore

from firmware_emu.autopilot import Autopilot, Firmware, FirmwareConfig, autopilot_params_for
from firmware_emu.autopilot.types import AutopilotMode, FailsafeStage
from firmware_emu.physics.imu import ImuSample
from firmware_emu.physics.vehicles import HORC250
from groundstation.protocol import auth, v2
from groundstation.protocol.chaskey import Chaskey
from groundstation.protocol.messages import Command, CommandKind, Setpoint
from groundstation.protocol.parser import VEHICLE_RECEIVES, vehicle_decoder
from tests.support import corruption as fuzz
from tests.support.forgery import forged, with_crc

KEY = bytes(range(7, 23))
REF_KEY = struct.pack("<4I", 0x833D3433, 0x009F389F, 0x2398E64F, 0x417ACF39)


def test_c_chaskey_matches_the_reference_vectors_and_the_python_one() -> None:
    assert struct.unpack("<4I", qlcore.chaskey(REF_KEY, bytes(range(16)), 8)) == (
        0x79271CA9, 0xD66A1C71, 0x81CA474E, 0x49831CAD,
    )  # fmt: skip
    assert struct.unpack("<4I", qlcore.chaskey(REF_KEY, b"", 8)) == (
        0x792E8FE5, 0x75CE87AA, 0x2D1450B5, 0x1191970B,
    )  # fmt: skip
    rng = np.random.default_rng(5)
    for _ in range(300):
        key, n = rng.bytes(16), int(rng.integers(0, 70))
        m = rng.bytes(n)
        for rounds in (8, 12):
            assert qlcore.chaskey(key, m, rounds) == Chaskey(key, rounds).tag(m), (n, rounds)


def test_c_siphash_matches_the_paper_and_the_siphash24_package() -> None:
    siphash24 = pytest.importorskip("siphash24", reason="test extra: siphash24")
    k = bytes(range(16))
    assert qlcore.siphash24(k, bytes(range(15))) == 0xA129CA6149BE45E5  # the paper's vector
    rng = np.random.default_rng(6)
    for _ in range(200):
        key, m = rng.bytes(16), rng.bytes(int(rng.integers(0, 40)))
        want = siphash24.siphash24(m, key=key).digest()
        assert struct.pack("<Q", qlcore.siphash24(key, m)) == want


def test_c_and_python_seal_byte_for_byte() -> None:
    rng = np.random.default_rng(7)
    msgs = fuzz.uplink_messages(rng, 500)
    enc = auth.AuthEncoder(KEY, 123_456)
    for m in msgs:
        f = enc.encode(m)
        msg_id, seq, payload = v2.encode_payload(m)
        assert qlcore.seal_frame(KEY, msg_id, seq, payload, enc.counter) == f


def _sealed_streams(seed: int, n: int) -> list[fwdiff.Stream]:
    msgs = fuzz.uplink_messages(np.random.default_rng(seed), 2 * n)
    enc = auth.AuthEncoder(KEY, 1000)
    frames = [enc.encode(m) for m in msgs]
    return list(fwdiff.fuzz_streams(frames, fuzz.corrupt, len(fuzz.CLASSES), seed + 1))[:n]


@pytest.mark.slow  # 3,000 fuzzed streams, both decoders
def test_fuzzed_authenticated_streams_decode_identically() -> None:
    streams = _sealed_streams(301, 3000)
    py = vehicle_decoder(auth.Verifier(KEY, 1000))
    cc = qlcore.CoreV2Decoder(VEHICLE_RECEIVES, auth=(KEY, 1000))
    n = sum(fwdiff.compare_parsers(py, cc, s) for s in streams)
    c = py.counters
    assert n >= 2500  # the intact frames came through
    assert c.auth_stale > 0 and c.bad_crc > 0  # duplicated and held-back frames; noise
    assert cc.auth_highest == py.auth.highest  # type: ignore[union-attr]


def test_byte_soup_with_sealed_and_plain_frames_decodes_identically() -> None:
    rng = np.random.default_rng(11)
    enc = auth.AuthEncoder(KEY, 1)
    msgs = fuzz.uplink_messages(rng, 200)
    frames = [enc.encode(m) for m in msgs] + [v2.encode(m) for m in msgs[:50]]  # type: ignore[arg-type]
    py = vehicle_decoder(auth.Verifier(KEY))
    cc = qlcore.CoreV2Decoder(VEHICLE_RECEIVES, auth=(KEY, 0))
    for s in fwdiff.noise_streams(frames, 1500, 12):
        fwdiff.compare_parsers(py, cc, s)
    c = py.counters
    assert c.auth_missing > 0 and c.auth_stale > 0 and c.frames_ok > 0


@pytest.mark.slow  # 10^5 forged frames and 10^4 replays through both decoders (~10 s)
def test_no_forged_or_replayed_frame_is_accepted_by_the_twin_or_the_c_core() -> None:
    rng = np.random.default_rng(2026)
    msgs = fuzz.uplink_messages(rng, 100_000)
    pays = [v2.encode_payload(m) for m in msgs]  # type: ignore[arg-type]
    other = rng.bytes(16)
    real = [qlcore.seal_frame(KEY, i, s, p, 50_000 + k) for k, (i, s, p) in enumerate(pays)]
    wrong = [
        qlcore.seal_frame(other, i, s, p, 50_000 + k) if k % 3 == 1 else b""
        for k, (i, s, p) in enumerate(pays)
    ]
    bad, kinds = forged(real, wrong, rng)
    assert len(bad) == 100_000 and {kinds.count(k) for k in set(kinds)} <= {33_333, 33_334}
    genuine = real[:10_000]  # counters 50,000 … 59,999, accepted first, then replayed
    replays = [genuine[int(i)] for i in rng.integers(0, 10_000, 10_000)]
    for name, dec in (
        ("twin", vehicle_decoder(auth.Verifier(KEY, 49_999))),
        ("C", qlcore.CoreV2Decoder(VEHICLE_RECEIVES, cap=20_000, auth=(KEY, 49_999))),
    ):
        forged_in = dec.feed(b"".join(bad))
        assert forged_in == [], f"{name}: {len(forged_in)} forged frames accepted"
        c0 = dec.counters
        assert c0.frames_ok == 0 and c0.auth_bad > 90_000, (name, c0)
        assert len(dec.feed(b"".join(genuine))) == 10_000, name
        replayed = dec.feed(b"".join(replays))
        assert replayed == [], f"{name}: {len(replayed)} replays accepted"
        c = dec.counters
        assert c.frames_ok == 10_000 and c.auth_stale == 10_000, (name, c)


def test_the_eeprom_record_turns_authentication_on_and_an_erased_one_does_not() -> None:
    params = autopilot_params_for(HORC250)
    cc = qlcore.CoreFirmware(params, "v2", 1000)
    assert not cc.auth_from_record(b"\xff" * auth.RECORD_LEN)
    rec = bytearray(auth.eeprom_record(KEY, 777))
    rec[5] ^= 1
    assert not cc.auth_from_record(bytes(rec))  # CRC
    cc.receive(2000, v2.encode(Command(CommandKind.ARM, 1)))
    assert cc.counters.auth_missing == 0  # still unauthenticated
    assert cc.auth_from_record(auth.eeprom_record(KEY, 777)) and cc.auth_highest == 777
    cc.receive(3000, v2.encode(Command(CommandKind.ARM, 2)))
    cc.receive(4000, qlcore.seal_frame(KEY, 2, 3, bytes([2]), 777))  # at the floor: stale
    cc.receive(5000, qlcore.seal_frame(KEY, 2, 4, bytes([2]), 778))
    c = cc.counters
    assert (c.auth_missing, c.auth_stale, c.frames_ok) == (1, 1, 2) and cc.auth_highest == 778


BOOT_US = 1_000_003


def _fly(forge: bool) -> dict[str, list[tuple[int, str, str]]]:
    """Twin and C, authenticated: calibrate, arm and fly 1 s on sealed set points at 50 Hz,
    then 3 s of forged frames only (`forge`) or of silence. (tick, mode, failsafe) changes."""
    params = replace(autopilot_params_for(HORC250), calibration_delay_s=0.05)
    py = Firmware(Autopilot(params, t_boot=BOOT_US / 1e6), FirmwareConfig(radio_key=KEY))
    cc = qlcore.CoreFirmware(params, "v2", BOOT_US)
    cc.set_auth(KEY, 0)
    enc = auth.AuthEncoder(KEY, 1)
    evil = auth.AuthEncoder(bytes(16), 10**6)  # a neighbour with another key, fresh counters
    rng = np.random.default_rng(9)
    modes = {
        "twin": lambda t_us: (py.autopilot.mode.value, py.autopilot.failsafe.value),
        "C": lambda t_us: _c_state(cc.status(t_us)),
    }
    seen: dict[str, list[tuple[int, str, str]]] = {"twin": [], "C": []}
    for k in range(int(4.6 * 200)):
        t_us = BOOT_US + 7 + k * 5000
        data = b""
        if k == 300:
            data = enc.encode(Command(CommandKind.ARM, 1))
        elif 300 < k < 500 and k % 4 == 0:
            data = enc.encode(Setpoint(0.0, 0.0, 0.0, 1400.0, 0.0, k))
        elif k >= 500 and forge and k % 4 == 0:
            sp = Setpoint(0.3, 0.0, 0.0, 1900.0, 0.0, k)
            f = bytearray(enc.encode(sp)) if k % 8 else bytearray(evil.encode(sp))
            if k % 8:
                f[18:22] = rng.bytes(4)
                f = bytearray(with_crc(f))
            data = bytes(f)
        py.receive(t_us / 1e6, data)
        cc.receive(t_us, data)
        py.autopilot.step(t_us / 1e6, ImuSample(t_us / 1e6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        cc.step(t_us, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        for side, get in modes.items():
            state = get(t_us)
            if not seen[side] or seen[side][-1][1:] != state:
                seen[side].append((k, *state))
    assert py.counters.frames_ok == cc.counters.frames_ok == 50  # the arm and 49 set points
    if forge:
        assert py.counters.auth_bad == cc.counters.auth_bad == len(range(500, 920, 4))
    return seen


def _c_state(s: object) -> tuple[str, str]:
    modes = ("calibrating", "disarmed", "armed")
    stages = ("none", "level_descend", "motors_off")
    return modes[s.mode], stages[s.failsafe]  # type: ignore[attr-defined]


def test_the_twins_config_and_the_ground_objects_never_show_the_key() -> None:
    cfg = FirmwareConfig(radio_key=KEY, counter_floor=3)
    shown = [repr(cfg), str(cfg), repr(auth.Verifier(KEY)), repr(auth.AuthEncoder(KEY, 1))]
    assert all(KEY.hex() not in t and repr(KEY) not in t for t in shown)
    assert "counter_floor=3" in repr(cfg)


def test_a_vehicle_hearing_only_forged_frames_is_out_of_link_and_fails_safe() -> None:
    forged_run, silent_run = _fly(forge=True), _fly(forge=False)
    assert forged_run == silent_run  # the forged frames change nothing: same ticks as silence
    assert forged_run["twin"] == forged_run["C"]
    ticks = {(m, f): k for k, m, f in forged_run["twin"]}
    last_sp = 496  # the last genuine set point's tick
    armed = ticks[(AutopilotMode.ARMED.value, FailsafeStage.NONE.value)]
    descend = ticks[(AutopilotMode.ARMED.value, FailsafeStage.LEVEL_DESCEND.value)]
    off = ticks[(AutopilotMode.DISARMED.value, FailsafeStage.MOTORS_OFF.value)]
    assert armed == 300 and descend == last_sp + 100 and off == last_sp + 400  # 0.5 s, 2 s


@pytest.mark.slow  # builds and runs under simavr (~30 s)
def test_one_authenticated_iteration_fits_half_the_200_hz_period_under_simavr() -> None:
    r = qlcore.make("cycles-auth")
    m = re.search(r"max\s+(\d+) cycles\s+([\d.]+) %", r.stdout)
    assert m, r.stdout
    assert int(m.group(1)) <= 40_000  # every frame sealed and checked (Chaskey-12)
    assert "delay_cycles(10000) -> 10000" in r.stdout


@pytest.mark.slow  # the flight ELF (short calibration) with a key in its EEPROM, under simavr
def test_the_flight_elf_with_a_provisioned_key_takes_only_fresh_authenticated_commands(
    tmp_path: Path,
) -> None:
    from firmware_emu.hil import Chip
    from firmware_emu.hil.build import short_calibration_elf
    from groundstation.protocol.messages import CommandAck, Telemetry
    from groundstation.protocol.parser import ground_decoder

    if shutil.which("avr-objcopy") is None:
        pytest.skip("avr-objcopy (gcc-avr) is not installed")
    rec = tmp_path / "key.rec"
    rec.write_bytes(auth.eeprom_record(KEY, 5000))
    elf = tmp_path / "auth.elf"
    subprocess.run(
        ["avr-objcopy", "--add-section", f".eeprom={rec}", "--set-section-flags",
         ".eeprom=alloc,load,contents", "--change-section-address", ".eeprom=0x810000",
         str(short_calibration_elf()), str(elf)],
        check=True,
    )  # fmt: skip
    chip = Chip(elf)
    dec = ground_decoder()
    hz, step = 16_000_000, 16_000_000 // 200
    at_rest = (0.0, 0.0, 9.80665, 25.0, 0.0, 0.0, 0.0)

    def fly(seconds: float, data: bytes = b"") -> list[object]:
        if data:
            chip.uart_write(data)
        out: list[object] = []
        end = chip.cycles + int(seconds * hz)
        while chip.cycles < end:
            out += dec.feed(chip.step(chip.cycles + step, at_rest)[1])
        return out

    def last_tlm(msgs: list[object]) -> Telemetry:
        return [m for m in msgs if isinstance(m, Telemetry)][-1]

    arm = Command(CommandKind.ARM, 1)
    base = last_tlm(fly(3.6)).frames_bad  # calibrated (2 s delay + 1 s window)
    enc = auth.AuthEncoder(KEY, 5001)
    forged_arms = [
        v2.encode(arm),  # plain
        auth.AuthEncoder(bytes(16), 9000).encode(arm),  # another key
        auth.AuthEncoder(KEY, 4000).encode(arm),  # below the floor
    ]
    rng = np.random.default_rng(13)
    for _ in range(20):  # random tags on fresh counters
        f = bytearray(auth.AuthEncoder(KEY, 6000 + int(rng.integers(0, 10**6))).encode(arm))
        f[-6:-2] = rng.bytes(4)
        forged_arms.append(with_crc(f))
    msgs = fly(1.0, b"".join(forged_arms))
    t = last_tlm(msgs)
    assert not t.armed and not [m for m in msgs if isinstance(m, CommandAck)]
    assert t.frames_bad - base == len(forged_arms)
    good = enc.encode(arm)
    msgs = fly(0.3, good)
    acks = [m for m in msgs if isinstance(m, CommandAck)]
    assert len(acks) == 1 and acks[0].accepted and last_tlm(msgs).armed
    msgs = fly(0.3, enc.encode(Command(CommandKind.DISARM, 2)))
    assert not last_tlm(msgs).armed
    msgs = fly(0.3, good)  # the recorded ARM, replayed
    assert not last_tlm(msgs).armed and not [m for m in msgs if isinstance(m, CommandAck)]
    assert last_tlm(msgs).frames_bad - base == len(forged_arms) + 1
    chip.close()
