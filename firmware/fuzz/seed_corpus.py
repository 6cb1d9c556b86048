"""Seed corpora for the firmware fuzz targets, from the link bytes of real runs (MCAP logs).

    .venv/bin/python firmware/fuzz/seed_corpus.py --out firmware/fuzz/seeds LOG.mcap ...

Sources, per vehicle: lockstep logs (`firmware-emu sim`) carry `/<v>/fw/trace`, one record per
200 Hz tick with the bytes given to the firmware's receive, the reply and the IMU sample;
pty logs (`firmware-emu serve`, `groundstation --emulate`) carry `/<v>/serial/rx` and `tx`.
Each target gets its own input format (firmware/fuzz/README.md):

  v2       windows of the rx stream and of the tx stream (telemetry, acks, heartbeats)
  v1       the logged set points as v1 packets (no log is v1: v1 has no downlink), windows
  command  [config] + the decoded uplink as records: commands, wire set points, steps
  receive  [config] + the ticks as loop records: dt, rx bytes, IMU sample

File names are the SHA-1 of the content, as libFuzzer names corpus files.
"""

from __future__ import annotations

import argparse
import hashlib
import struct
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path

from groundstation.mcaplog import read_messages
from groundstation.protocol import Command, ProtocolError, Setpoint
from groundstation.protocol import v1 as proto_v1
from groundstation.protocol import v2 as proto_v2
from groundstation.protocol.parser import vehicle_decoder

TICK_DT_BYTE = 50  # 5 ms in fuzz_dt_us units of 100 us
CONFIG_V2_CAL2S = 2 << 1  # protocol v2, calibration delay 2 s (fuzz_params choice 2)
WINDOW = 192  # bytes per raw window
MAX_PER_KIND = 24  # files per target and source kind
MAX_TICKS = 1200  # loop records per seed (6 s at 200 Hz: calibration, arming, flight)
LINK_LOST_TICK = 700  # 3.5 s: after arming (3.0 s with a 2 s delay), so the failsafe runs


def _sha(data: bytes) -> str:
    return hashlib.sha1(data).hexdigest()


def _i8(x: float, scale: float) -> int:
    return max(-128, min(127, round(x / scale))) & 0xFF


def imu_bytes(imu: list[float]) -> bytes:
    """fuzz_imu kind 0: roll, pitch at 4 mrad, one rate (p) at 10 mrad/s."""
    if len(imu) < 7:
        return bytes([0, 0, 0, 0])
    _t, roll, pitch, _yaw, p, _q, _r = imu[:7]
    return bytes([0, _i8(roll, 0.004), _i8(pitch, 0.004), _i8(p, 0.01)])


def ticks(path: Path) -> dict[str, list[tuple[float, bytes, list[float]]]]:
    """Per vehicle: (t, rx, imu) of each logged 200 Hz tick."""
    out: dict[str, list[tuple[float, bytes, list[float]]]] = {}
    for m in read_messages(path):
        if m.topic.endswith("/fw/trace"):
            d = m.data
            out.setdefault(m.topic.split("/")[1], []).append(
                (float(d["t"]), bytes.fromhex(d["rx"]), list(d.get("imu") or []))
            )
    return out


def streams(path: Path) -> dict[str, bytes]:
    """Per '<vehicle>/<rx|tx>': the concatenated link bytes (trace rx and replies, serial rx/tx)."""
    out: dict[str, bytearray] = {}
    for m in read_messages(path):
        parts = m.topic.split("/")
        if m.topic.endswith("/fw/trace"):
            out.setdefault(f"{parts[1]}/rx", bytearray()).extend(bytes.fromhex(m.data["rx"]))
            out.setdefault(f"{parts[1]}/tx", bytearray()).extend(bytes.fromhex(m.data["reply"]))
        elif len(parts) >= 4 and parts[2] == "serial" and parts[3] in ("rx", "tx"):
            out.setdefault(f"{parts[1]}/{parts[3]}", bytearray()).extend(
                bytes.fromhex(m.data["hex"])
            )
    return {k: bytes(v) for k, v in out.items() if v}


def windows(data: bytes, size: int = WINDOW, limit: int = MAX_PER_KIND) -> Iterator[bytes]:
    step = max(size, len(data) // max(1, limit))
    for i in range(0, max(1, len(data) - size + 1), step):
        yield data[i : i + size]


def v1_stream(rx: bytes) -> bytes:
    """The uplink's set points re-encoded as v1 packets (what a v1 ground station would send)."""
    out = bytearray()
    for msg in vehicle_decoder().feed(rx):
        if isinstance(msg, Setpoint):
            try:
                out += proto_v1.encode_setpoint(msg)
            except ProtocolError:
                continue
    return bytes(out)


def _u16(v: int) -> bytes:
    return struct.pack("<H", v & 0xFFFF)


def command_seed(tk: list[tuple[float, bytes, list[float]]], drop_after_arm: bool) -> bytes:
    """fuzz_command records: each decoded uplink message at its tick, one step per tick."""
    out = bytearray([CONFIG_V2_CAL2S])
    dec = vehicle_decoder()
    armed = False
    for _t, rx, imu in tk[:MAX_TICKS]:
        dt = TICK_DT_BYTE
        for msg in dec.feed(rx):
            if armed and drop_after_arm:
                continue
            if isinstance(msg, Command):
                out += bytes([0, dt, int(msg.kind)])
                armed = armed or int(msg.kind) == 1
            elif isinstance(msg, Setpoint):
                payload = proto_v2.encode(msg)[4:-2]  # the wire fields, as on the link
                out += bytes([1 | ((msg.seq & 0x3F) << 2), dt]) + payload
            else:
                continue
            dt = 0
        out += bytes([3, dt]) + imu_bytes(imu)
    return bytes(out)


def receive_seed(
    tk: list[tuple[float, bytes, list[float]]], config: int, drop_after: int | None
) -> bytes:
    """fuzz_receive loop records: one per tick (ticks with over 63 rx bytes split, dt 0)."""
    out = bytearray([config])
    for i, (_t, rx, imu) in enumerate(tk[:MAX_TICKS]):
        if drop_after is not None and i >= drop_after:
            rx = b""
        chunks = [rx[j : j + 63] for j in range(0, len(rx), 63)] or [b""]
        for k, chunk in enumerate(chunks):
            out += bytes([TICK_DT_BYTE if k == 0 else 0, len(chunk)]) + chunk + imu_bytes(imu)
    return bytes(out)


def seeds(paths: Iterable[Path]) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {"v1": [], "v2": [], "command": [], "receive": []}
    for path in paths:
        for key, data in sorted(streams(path).items()):
            out["v2"] += windows(data)
            if key.endswith("/rx"):
                out["v1"] += windows(v1_stream(data), size=9 * 12)
        for _vehicle, tk in sorted(ticks(path).items()):
            out["command"] += [command_seed(tk, False), command_seed(tk, True)]
            for boot in range(4):  # each boot time of fuzz_boot_us: near the clock's wraps
                out["receive"].append(receive_seed(tk, CONFIG_V2_CAL2S | (boot << 3), None))
            out["receive"].append(receive_seed(tk, CONFIG_V2_CAL2S, LINK_LOST_TICK))  # link lost
            out["receive"].append(receive_seed(tk, CONFIG_V2_CAL2S | 1, None))  # the bytes as v1
    return out


def write(out_dir: Path, corpus: dict[str, list[bytes]]) -> dict[str, int]:
    counts = {}
    for target, items in corpus.items():
        d = out_dir / target
        d.mkdir(parents=True, exist_ok=True)
        unique = {_sha(b): b for b in items if b}
        for name, data in unique.items():
            (d / name).write_bytes(data)
        counts[target] = len(unique)
    return counts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="+", type=Path, help="MCAP logs (lockstep or pty runs)")
    ap.add_argument("--out", type=Path, required=True, help="corpus root: OUT/<target>/")
    args = ap.parse_args(argv)
    missing = [p for p in args.logs if not p.is_file()]
    if missing:
        print(f"seed_corpus: no such log: {', '.join(map(str, missing))}", file=sys.stderr)
        return 2
    counts = write(args.out, seeds(args.logs))
    for target, n in counts.items():
        print(f"{target}: {n} seed files in {args.out / target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
