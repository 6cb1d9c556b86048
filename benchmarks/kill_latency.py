"""How long an operator's command takes from the UI to the serial port: kill against arm.

The runtime (`RuntimeProcess`, its own process, as under the TUI) links to one vehicle over a
pty that this process holds the other end of; no emulator: the bytes written to the port are
what is measured. This process plays the UI and sends, at random phases of the runtime's
period, `kill` and `arm` alternately; a reader thread decodes the pty's bytes (the vehicle's
v2 decoder) and timestamps the first frame of each new command (CLOCK_MONOTONIC is one clock
for all processes).

Arm is the baseline, in the same run: an ordinary request, handled at once except in the
guard before a tick (`runtime_io.INPUT_GUARD_S`, growing with the input handling seen lately),
where it waits for the tick. A kill (`runtime_requests.is_urgent`) is handled in the guard
too. Prints latency p50/p99/max per kind and the ratios kill/arm.

    .venv/bin/python benchmarks/kill_latency.py [--seconds 30] [--rate 20]
"""

from __future__ import annotations

import argparse
import os
import random
import select
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from groundstation.bus import VehicleAction
from groundstation.protocol.messages import Command, CommandKind
from groundstation.protocol.parser import vehicle_decoder
from groundstation.runtime.loop import apply_scheduling
from groundstation.runtime.process import RuntimeProcess
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.shell import RuntimeOptions
from groundstation.runtime.vehicle import VehiclePort
from groundstation.station.config import default_vehicles


class PortReader(threading.Thread):
    """Reads the vehicle's end of the pty; the monotonic time each command seq first appears."""

    def __init__(self, fd: int) -> None:
        super().__init__(daemon=True)
        self.fd = fd
        self.seen: dict[tuple[CommandKind, int], list[float]] = {}  # seq wraps at 256
        self.stop = False
        self.scheduling = ""

    def run(self) -> None:
        self.scheduling = apply_scheduling("fifo")  # its wake-ups are not what is measured
        dec = vehicle_decoder()
        while not self.stop:
            ready, _, _ = select.select([self.fd], [], [], 0.1)
            if not ready:
                continue
            t = time.monotonic()
            try:
                data = os.read(self.fd, 4096)
            except OSError:
                return
            for m in dec.feed(data):
                if isinstance(m, Command):
                    self.seen.setdefault((m.kind, m.seq), []).append(t)


def run(seconds: float, rate_hz: float) -> dict[str, list[float]]:
    master, slave = os.openpty()
    reader = PortReader(master)
    reader.start()
    with tempfile.TemporaryDirectory() as tmp:
        client = RuntimeProcess(
            RuntimeOptions(
                vehicles=default_vehicles(1),
                links=(VehiclePort("quad1", os.ttyname(slave)),),
                settings=RuntimeSettings(rate_hz=rate_hz),
                log_path=str(Path(tmp) / "gs.mcap"),
            )
        )
        sent: list[tuple[CommandKind, int, float]] = []
        try:
            deadline = time.monotonic() + 30.0
            while not any(
                getattr(i, "message", "").startswith("quad1: link up") for i in client.poll()
            ):
                if time.monotonic() > deadline:
                    raise SystemExit("the runtime never opened the pty")
                time.sleep(0.05)
            apply_scheduling("fifo")  # the UI's send times are not what is measured either
            time.sleep(1.5)  # past the runtime's warm-up
            rng = random.Random(1)
            seq = 0
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                kind = CommandKind.KILL if seq % 2 == 0 else CommandKind.ARM
                seq = (seq + 1) & 0xFF
                t = time.monotonic()
                client.send(VehicleAction("quad1", "kill" if kind is CommandKind.KILL else "arm"))
                sent.append((kind, seq, t))
                time.sleep(0.08 + rng.uniform(0.0, 1.0 / rate_hz))  # every phase of the period
                client.poll()
            time.sleep(0.3)
        finally:
            client.stop()
            reader.stop = True
            os.close(slave)
    out: dict[str, list[float]] = {"kill": [], "arm": []}
    missing = 0
    for kind, s, t in sent:
        got = [x for x in reader.seen.get((kind, s), []) if x >= t]
        if not got:
            missing += 1
            continue
        out["kill" if kind is CommandKind.KILL else "arm"].append(got[0] - t)
    print(f"  scheduling: UI and port reader {reader.scheduling}")
    if missing:
        print(f"  {missing} of {len(sent)} commands not seen on the port")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--rate", type=float, default=20.0)
    args = ap.parse_args()
    lat = run(args.seconds, args.rate)
    stats = {}
    print(f"UI → serial port latency, runtime at {args.rate:g} Hz, {args.seconds:g} s")
    for kind, xs in lat.items():
        a = np.asarray(xs) * 1e3
        stats[kind] = (np.percentile(a, 50), np.percentile(a, 99), a.max())
        print(
            f"  {kind:5s} n={len(a):4d}  p50 {stats[kind][0]:6.2f} ms  "
            f"p99 {stats[kind][1]:6.2f} ms  max {stats[kind][2]:6.2f} ms  "
            f"> 2 ms: {int((a > 2.0).sum())}"
        )
    k, b = stats["kill"], stats["arm"]
    print(f"  kill/arm: p50 ×{k[0] / b[0]:.2f}  p99 ×{k[1] / b[1]:.2f}  max ×{k[2] / b[2]:.2f}")


if __name__ == "__main__":
    main()
