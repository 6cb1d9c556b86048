"""Protocol throughput: encode and parse frames/s for v1 and v2, against pymavlink in the same run.

Baseline: pymavlink (pure Python, `pymavlink.dialects.v20.common`) encoding and parsing the same
number of MAVLink 2 SET_ATTITUDE_TARGET frames, the nearest MAVLink message to our setpoint.
Parsing is timed twice: in 4 kB chunks (a serial read) and one byte at a time (as firmware reads).
Ratios > 1 mean faster than pymavlink. The link needs 2 × 50 = 100 setpoint frames/s.

    .venv/bin/python benchmarks/protocol_throughput.py [--frames 20000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable, Sequence

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from groundstation.protocol import v1, v2
from groundstation.protocol.messages import Setpoint
from groundstation.protocol.parser import vehicle_decoder


class _Sink:
    """Bytes sink for pymavlink's `MAVLink(file)`."""

    def __init__(self) -> None:
        self.data = bytearray()

    def write(self, b: bytes) -> None:
        self.data += b


def best_of(repeat: int, fn: Callable[[], object]) -> float:
    """Shortest wall time of ``repeat`` calls [s]."""
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def chunked(data: bytes, size: int) -> list[bytes]:
    return [data[i : i + size] for i in range(0, len(data), size)]


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    n, rep = args.frames, args.repeat
    rng = np.random.default_rng(0)
    att = rng.uniform(-0.3, 0.3, (n, 4))
    thr = rng.uniform(1100, 1900, n)
    sps = [
        Setpoint(float(a), float(b), float(c), float(t), float(d), i)
        for i, ((a, b, c, d), t) in enumerate(zip(att, thr, strict=True))
    ]
    mav = mavlink2.MAVLink(_Sink(), srcSystem=255, srcComponent=190)

    def mav_encode() -> list[bytes]:
        out = []
        for s, t in zip(sps, thr, strict=True):
            cr, sr = math.cos(s.roll / 2), math.sin(s.roll / 2)  # roll-only quaternion is
            q = [cr, sr, 0.0, 0.0]  # enough to fill the fields with real numbers
            msg = mav.set_attitude_target_encode(0, 1, 1, 0b111, q, 0.0, 0.0, 0.0, t / 2000)
            out.append(msg.pack(mav))
        return out

    encoders: dict[str, Callable[[], list[bytes]]] = {
        "pymavlink": mav_encode,
        "v1": lambda: [v1.encode_setpoint(s) for s in sps],
        "v2": lambda: [v2.encode(s) for s in sps],
    }
    streams = {k: b"".join(f()) for k, f in encoders.items()}

    def parse(kind: str, chunks: list[bytes], expect: int) -> Callable[[], int]:
        def run() -> int:
            got = 0
            if kind == "pymavlink":
                p = mavlink2.MAVLink(None)
                for c in chunks:
                    got += len(p.parse_buffer(c) or ())
            else:
                d = v1.V1Decoder() if kind == "v1" else vehicle_decoder()
                for c in chunks:
                    got += len(d.feed(c))
            assert got == expect, (kind, got, expect)
            return got

        return run

    n_bytewise = max(1, n // 10)  # byte at a time on a tenth of the frames
    rows = []
    for kind in ("pymavlink", "v1", "v2"):
        stream = streams[kind]
        frame_len = len(stream) // n
        enc = n / best_of(rep, encoders[kind])
        par = n / best_of(rep, parse(kind, chunked(stream, 4096), n))
        head = chunked(stream[: frame_len * n_bytewise], 1)
        par1 = n_bytewise / best_of(rep, parse(kind, head, n_bytewise))
        rows.append((kind, frame_len, enc, par, par1))

    base = rows[0]
    print(f"{n} setpoint frames, best of {rep}; pymavlink {mavlink2.WIRE_PROTOCOL_VERSION} "
          "SET_ATTITUDE_TARGET as the baseline")  # fmt: skip
    print(f"{'format':10s} {'bytes':>5s} {'encode/s':>10s} {'×':>6s} {'parse/s':>10s} {'×':>6s} "
          f"{'bytewise/s':>10s} {'×':>6s}")  # fmt: skip
    for kind, flen, enc, par, par1 in rows:
        print(
            f"{kind:10s} {flen:5d} {enc:10.0f} {enc / base[2]:6.2f} {par:10.0f} "
            f"{par / base[3]:6.2f} {par1:10.0f} {par1 / base[4]:6.2f}"
        )
    need = 100.0
    v2_parse = rows[2][3]
    print(f"v2 parse headroom over 2 vehicles × 50 Hz: {v2_parse / need:.0f}×")


if __name__ == "__main__":
    main()
