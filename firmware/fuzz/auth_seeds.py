"""Seeds for firmware/fuzz/fuzz_auth.cpp (op format in its header comment):
``.venv/bin/python firmware/fuzz/auth_seeds.py firmware/fuzz/seeds/auth``.

The RAW seed's frames are sealed by the Python ground side (groundstation.protocol.auth),
so the C decoder starts from frames the other implementation made.
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

from groundstation.protocol.auth import AuthEncoder, eeprom_record, seal_frame
from groundstation.protocol.chaskey import Chaskey
from groundstation.protocol.crc import crc16
from groundstation.protocol.messages import Command, CommandKind, Heartbeat, Setpoint

KEY0 = bytes(
    [0x51, 0x4C, 0x2D, 0x66, 0x75, 0x7A, 0x7A, 0x2D, 0x6B, 0x65, 0x79, 0x2D, 0x31, 0x00, 0x9E, 0x37]
)
RAW, SEAL, REPLAY, TAMPER, FORGE, WRONGKEY, PLAIN, PREFIX, FLUSH, DUP, RECORD = range(11)
ALT, FLUSH_FIRST = 0x40, 0x80
SP, CMD, HB = 0, 3, 5  # message selectors


def sp_payload(roll: int, pitch: int, yaw: int, thrust: int, mocap: int) -> bytes:
    return struct.pack("<hhhHh", roll, pitch, yaw, thrust, mocap)


def msg(sel: int, seq: int, payload: bytes) -> bytes:
    return bytes((sel, seq)) + payload


def fresh(d: int = 0) -> bytes:  # counter mode 0: highest + 1 + d
    return bytes((0, d))


def seal(sel: int, seq: int, payload: bytes, counter: bytes = fresh(), flags: int = ALT) -> bytes:
    return bytes((SEAL | flags,)) + msg(sel, seq, payload) + counter


def raw(b: bytes) -> bytes:
    assert len(b) < 64
    return bytes((RAW, len(b))) + b


HOVER = sp_payload(0, 0, 0, 12000, 0)
TILT = sp_payload(500, -300, 9000, 14000, 8900)


def seeds() -> dict[str, bytes]:
    s: dict[str, bytes] = {}
    # genuine set points and commands, fresh counters (key 0, floor 0)
    s["sealed-setpoints-commands"] = bytes((0x00,)) + b"".join(
        [
            seal(SP, 1, HOVER),
            seal(SP, 2, TILT),
            seal(CMD, 3, bytes((3,))),  # CALIBRATE
            seal(CMD, 4, bytes((1,))),  # ARM
            seal(HB, 5, struct.pack("<IB", 1234, 2)),
            seal(SP, 6, HOVER, fresh(200)),
            seal(CMD, 7, bytes((2,))),  # DISARM
        ]
    )
    # replays, older counters, altered and forged frames (floor 1000)
    s["replay-tamper-forge"] = bytes((0x02,)) + b"".join(
        [
            seal(SP, 1, HOVER),
            bytes((REPLAY, 0)),
            seal(SP, 2, TILT, bytes((1, 0))),  # the highest again: stale
            seal(CMD, 3, bytes((1,))),
            bytes((TAMPER, 0, 3, 0x01)),  # seq altered, CRC fixed: bad tag
            bytes((TAMPER | 0x10, 1, 0, 0x00)),  # counter bumped above the highest, old tag
            bytes((TAMPER | ALT, 0, 5, 0x10)),  # altered, CRC not fixed
            bytes((FORGE,)) + msg(SP, 9, HOVER) + bytes(8),
            bytes((FORGE | 0x10,)) + msg(CMD, 10, bytes((1,))) + bytes(8),
            bytes((PLAIN | ALT,)) + msg(SP, 11, HOVER),
            bytes((PLAIN | ALT,)) + msg(CMD, 12, bytes((1,))),
            bytes((WRONGKEY | ALT,)) + msg(SP, 13, HOVER) + fresh(),
            bytes((WRONGKEY | ALT | 0x10,)) + msg(SP, 14, HOVER) + fresh(),
            bytes((WRONGKEY | ALT | 0x20,)) + msg(CMD, 15, bytes((1,))) + fresh(),
            bytes((WRONGKEY | ALT | 0x30,)) + msg(SP, 16, HOVER) + fresh(),
            seal(SP, 17, HOVER),
        ]
    )
    # frames sealed by the Python ground side, as raw link bytes
    mac = Chaskey(KEY0)
    enc = AuthEncoder(KEY0, start=1)
    f1 = enc.encode(Setpoint(0.0, 0.0, 0.1, 1200.0, 0.1, seq=1))
    f2 = enc.encode(Command(CommandKind.ARM, seq=2))
    f3 = enc.encode(Heartbeat(uptime_s=3.5, seq=3))
    f4 = enc.encode(Setpoint(0.05, -0.05, 0.0, 1300.0, 0.0, seq=4))
    body = bytearray(seal_frame(mac, 1, 5, HOVER, 99))
    body[4] ^= 0x20  # altered payload, CRC fixed below: bad tag
    body[-2:] = crc16(bytes(body[1:-2])).to_bytes(2, "little")
    plain = bytes((0xA5, 10, 1, 6)) + HOVER
    plain += crc16(plain[1:]).to_bytes(2, "little")
    s["raw-python-sealed"] = bytes((0x00,)) + b"".join(
        raw(x) for x in (f1, f2, f3, f1, f4, bytes(body), plain, f2 + f4) if x
    )
    # the top of the counter with the floor 2^32 - 16, key 1, provisioned from a record
    s["floor-top-record"] = bytes((0x0F,)) + b"".join(
        [
            seal(SP, 1, HOVER, bytes((2, 0))),  # the floor itself: stale
            seal(SP, 2, HOVER, bytes((5, 1))),  # 2^32 - 2
            seal(SP, 3, HOVER, bytes((5, 0))),  # 2^32 - 1
            seal(SP, 4, HOVER, fresh()),  # wraps to 0: stale
            seal(CMD, 5, bytes((1,)), bytes((4, 1, 0, 0, 0))),  # 1: stale
        ]
    )
    # partial frames, idle flushes, junk before a frame, a frame again
    s["prefix-flush-junk"] = bytes((0x00,)) + b"".join(
        [
            seal(SP, 1, HOVER),
            bytes((PREFIX, 0, 9)),
            seal(SP, 2, TILT),  # after a partial frame: found by the re-scan
            bytes((PREFIX, 0, 20)),
            bytes((FLUSH,)),
            raw(bytes((0xA5, 0x12, 0x81, 0x00, 0xA5))),
            seal(CMD, 3, bytes((3,))),
            bytes((DUP,)),  # the same frame again: stale
            seal(SP, 4, HOVER, flags=ALT | FLUSH_FIRST),
        ]
    )
    # a genuine frame with a field out of range passes auth (the counter moves), then is dropped
    s["implausible-genuine"] = bytes((0x00,)) + b"".join(
        [
            seal(SP, 1, sp_payload(0, 0, 0, 0, 0), fresh(10)),  # thrust 0
            seal(SP, 2, HOVER, fresh(0)),
            seal(SP, 3, HOVER, bytes((1, 5))),  # below the implausible frame's counter: stale
            seal(CMD, 4, bytes((9,)), fresh()),  # command kind 9
            seal(SP, 5, HOVER, fresh()),
        ]
    )
    rec = eeprom_record(KEY0, 1000)
    s["records"] = (
        bytes((0x08,))
        + b"".join(
            [
                bytes((RECORD, 0)) + rec,  # valid
                bytes((RECORD, 0)) + b"\xff" * 26,  # erased EEPROM
                bytes((RECORD, 3 | (7 << 2) | (3 << 5))) + rec,  # valid, then one bit flipped
                bytes((RECORD, 1)) + rec[:24] + b"\x00\x00",  # magic, wrong CRC
                seal(SP, 1, HOVER),
            ]
        )
    )
    return s


def main() -> None:
    if len(sys.argv) != 2 or sys.argv[1].startswith("-"):
        sys.exit("usage: auth_seeds.py OUT_DIR")
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    for name, data in seeds().items():
        (out / name).write_bytes(data)
        print(name, len(data))


if __name__ == "__main__":
    main()
