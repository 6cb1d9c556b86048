"""Authenticated v2 frames in the protocol package (groundstation/protocol/auth.py, chaskey.py):
the MAC against its reference vectors, the frame layout, what is covered (the vehicle's
identity too), counters and replays, the decoder with and without authentication, the EEPROM
record. The C core's agreement and the 10^5-forgery run are in tests/firmware/test_firmware_auth.py.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest

from groundstation.keys import Secret
from groundstation.protocol import auth, v2
from groundstation.protocol.chaskey import Chaskey
from groundstation.protocol.crc import crc16
from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.messages import Command, CommandKind, Heartbeat, Setpoint
from groundstation.protocol.parser import vehicle_decoder

# Chaskey (8 rounds) reference vectors (Mouha's chaskey.c: key below, message bytes 0..i-1)
REF_KEY = struct.pack("<4I", 0x833D3433, 0x009F389F, 0x2398E64F, 0x417ACF39)
REF = {
    0: (0x792E8FE5, 0x75CE87AA, 0x2D1450B5, 0x1191970B),
    1: (0x13A9307B, 0x50E62C89, 0x4577BD88, 0xC0BBDC18),
    2: (0x55DF8922, 0x2C7FF577, 0x73809EF4, 0x4E5084C0),
    15: (0x51B94DA4, 0xEFCC4DE8, 0x192412EA, 0xBBC170DD),
    16: (0x79271CA9, 0xD66A1C71, 0x81CA474E, 0x49831CAD),
    17: (0x048DA968, 0x4E25D096, 0x2D6CF897, 0xBC3959CA),
    31: (0xBBDD0C2D, 0xFAB6FCD9, 0xDCCC080E, 0x9F04B41F),
    32: (0x60B3F7AF, 0x37EEE7C8, 0x836CFD98, 0x782CA060),
    33: (0xDF44EA33, 0xB0B2C398, 0x0583CE6F, 0x846D823E),
    63: (0x9047FAD7, 0x88136D8C, 0xA488286B, 0x7FE9352C),
}
KEY = bytes(range(100, 116))
SP = Setpoint(0.1, -0.05, 1.0, 1300.0, 1.0, 7)


@pytest.mark.parametrize("n", sorted(REF))
def test_chaskey_8_matches_the_reference_vectors(n: int) -> None:
    assert struct.unpack("<4I", Chaskey(REF_KEY, rounds=8).tag(bytes(range(n)))) == REF[n]


def test_chaskey_12_differs_from_8_and_keys_must_be_16_bytes() -> None:
    m = bytes(range(16))
    assert Chaskey(REF_KEY).tag(m) != Chaskey(REF_KEY, rounds=8).tag(m)
    assert "key=<hidden>" in repr(Chaskey(REF_KEY))
    with pytest.raises(ValueError, match="16 bytes"):
        Chaskey(b"short")


def test_a_sealed_setpoint_is_24_bytes_laid_out_as_specified() -> None:
    f = auth.AuthEncoder(KEY, 1000).encode(SP)
    payload = v2.encode_payload(SP)[2]
    assert len(f) == 24 == v2.frame_len(v2.MsgId.SETPOINT) + auth.AUTH_LEN
    assert f[0] == v2.SYNC and f[1] == 18 and f[2] == 0x81 and f[3] == 7
    assert f[4:14] == payload and struct.unpack_from("<I", f, 14) == (1000,)
    assert f[18:22] == Chaskey(KEY).tag(f[2:18])[:4]  # id, seq, payload, counter: one block
    assert int.from_bytes(f[22:], "little") == crc16(f[1:22])


def test_the_tag_covers_every_byte_of_id_seq_payload_and_counter() -> None:
    f = auth.AuthEncoder(KEY, 5).encode(SP)
    for pos in range(2, 18):
        for bit in range(8):
            g = bytearray(f)
            g[pos] ^= 1 << bit
            assert auth.Verifier(KEY).check(g) is auth.TagVerdict.BAD_TAG, (pos, bit)
    assert auth.Verifier(KEY).check(f) is auth.TagVerdict.OK


def test_a_frame_for_quad1_does_not_verify_on_quad2_with_the_same_key_file() -> None:
    secret = Secret(bytes(range(32)))
    k1, k2 = auth.radio_key(secret, "quad1"), auth.radio_key(secret, "quad2")
    assert len(k1) == 16 and k1 != k2
    f = auth.AuthEncoder(k1, 10).encode(SP)
    assert auth.Verifier(k2).check(f) is auth.TagVerdict.BAD_TAG
    assert auth.Verifier(k1).check(f) is auth.TagVerdict.OK


def test_counters_must_rise_replays_and_old_frames_are_stale() -> None:
    enc = auth.AuthEncoder(KEY, 100)
    frames = [enc.encode(Heartbeat(1.0, 2, i)) for i in range(5)]
    assert auth.Verifier(KEY, floor=100).check(frames[0]) is auth.TagVerdict.STALE  # not above
    ver = auth.Verifier(KEY, floor=99)
    assert [ver.check(f) for f in frames] == [auth.TagVerdict.OK] * 5
    assert ver.highest == 104
    assert {ver.check(f) for f in frames} == {auth.TagVerdict.STALE}
    floor = auth.Verifier(KEY, floor=102)
    assert [floor.check(f) for f in frames] == [auth.TagVerdict.STALE] * 3 + [
        auth.TagVerdict.OK
    ] * 2


def test_the_ground_counter_restarts_above_what_it_used_before() -> None:
    created = 1_765_000_000.0
    first = auth.start_counter(created, created + 3600.0)
    assert first == 3600 * auth.TICK_HZ
    enc = auth.AuthEncoder(KEY, first)
    for i in range(50 * 60):  # one minute at 50 Hz, faster than any real uplink (~52/s)
        enc.encode(Setpoint(0.0, 0.0, 0.0, 1200.0, 0.0, i))
    assert auth.start_counter(created, created + 3660.0) > enc.counter  # a restart a minute on
    assert auth.start_counter(created, created - 5.0) == 1  # clock before creation: still > 0
    with pytest.raises(ProtocolError, match="make a new key"):
        auth.start_counter(created, created + 2.2 * 365 * 86400)
    late = auth.AuthEncoder(KEY, auth.COUNTER_MAX)
    late.encode(SP)
    with pytest.raises(ProtocolError, match="exhausted"):
        late.encode(SP)


def test_without_authentication_the_decoder_is_unchanged_and_sealed_frames_are_unknown() -> None:
    plain = vehicle_decoder()
    f = auth.AuthEncoder(KEY, 1).encode(SP)
    assert plain.feed(v2.encode(SP) + f) == [v2.decode_payload(1, 7, v2.encode_payload(SP)[2])]
    c = plain.counters
    assert (c.frames_ok, c.unknown_id, c.auth_missing, c.auth_bad, c.auth_stale) == (1, 1, 0, 0, 0)


def test_with_authentication_plain_forged_and_stale_frames_are_counted_and_dropped() -> None:
    d = vehicle_decoder(auth.Verifier(KEY))
    enc = auth.AuthEncoder(KEY, 1)
    good = [enc.encode(SP), enc.encode(Command(CommandKind.ARM, 1))]
    forged = bytearray(auth.AuthEncoder(bytes(16), 50).encode(SP))
    stream = v2.encode(SP) + good[0] + bytes(forged) + good[1] + good[0]
    msgs = d.feed(stream)
    assert [type(m).__name__ for m in msgs] == ["Setpoint", "Command"]
    assert msgs[0] == v2.decode_payload(1, 7, v2.encode_payload(SP)[2])
    c = d.counters
    assert (c.frames_ok, c.auth_missing, c.auth_bad, c.auth_stale) == (2, 1, 1, 1)
    assert c.frames_bad == 3 and d.pending == 0


def test_random_tags_never_verify_in_10_4_tries() -> None:
    rng = np.random.default_rng(3)
    enc = auth.AuthEncoder(KEY, 1)
    ver = auth.Verifier(KEY)
    ok = 0
    for _ in range(10_000):
        g = bytearray(enc.encode(SP))
        g[18:22] = rng.bytes(4)
        ok += ver.check(g) is auth.TagVerdict.OK
    assert ok == 0  # chance of one success: 10^4 / 2^32 ≈ 2e-6


def test_the_eeprom_record_is_magic_key_floor_crc() -> None:
    rec = auth.eeprom_record(KEY, 0x01020304)
    assert len(rec) == auth.RECORD_LEN == 26
    assert rec[:4] == b"QLA1" and rec[4:20] == KEY and rec[20:24] == bytes((4, 3, 2, 1))
    assert int.from_bytes(rec[24:], "little") == crc16(rec[:24])
    with pytest.raises(ProtocolError, match="16 bytes"):
        auth.eeprom_record(b"x", 0)


def test_codec_for_seals_on_the_ground_and_checks_on_the_vehicle() -> None:
    from groundstation.protocol.codecs import codec_for

    ground = codec_for("v2", "ground", auth.AuthEncoder(KEY, 10))
    vehicle = codec_for("v2", "vehicle", auth.Verifier(KEY, 9))
    assert ground.encoder is not None and vehicle.decoder is not None
    f = ground.encoder.encode(SP)
    assert len(f) == 24 and len(vehicle.decoder.feed(f + f + v2.encode(SP))) == 1
    with pytest.raises(ProtocolError, match="v2"):
        codec_for("v1", "ground", auth.AuthEncoder(KEY, 1))
    with pytest.raises(ProtocolError, match="Verifier"):
        codec_for("v2", "vehicle", auth.AuthEncoder(KEY, 1))  # type: ignore[arg-type]
