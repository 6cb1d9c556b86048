"""Log I/O: write a synthetic 10-minute two-vehicle log at the real rates, then time
open+index, a seek to the middle, and decoding it all (indexed reader vs our streaming one).

    .venv/bin/python benchmarks/log_io.py [--minutes 10] [--out /tmp/bench.mcap]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from mcap.reader import make_reader

from groundstation.mcaplog import LogWriter, pose_in_frame, read_messages, vehicle_state
from groundstation.mcaplog.recover import recover


def write_log(path: Path, minutes: float) -> int:
    sim = [0.0]
    n = 0
    with LogWriter(path, clock=lambda: sim[0]) as w:  # a chunk per simulated second
        for k in range(round(minutes * 60 * 200)):  # 200 Hz ticks
            t = k / 200
            sim[0] = t
            tn = round(t * 1e9)
            for v in ("quad1", "quad2"):
                imu = [t, 0.01, 0.02, 0.0, 0.1, 0.2, 0.3]
                tr = {"t": t, "rx": "", "reply": "", "imu": imu, "pulses_us": [1500.0] * 4}
                w.write(f"/{v}/fw/trace", tn, tr)
                n += 1
                if k % 2 == 0:  # 100 Hz truth, imu, motors
                    p = (0.1, 0.2, 1.0 + 1e-3 * k)
                    w.write(f"/{v}/truth/pose", tn, pose_in_frame(tn, p, 0.0, 0.0, 0.0))
                    st = vehicle_state(t, p, (0, 0, 0), (0, 0, 0), (0, 0, 0), [800.0] * 4)
                    w.write(f"/{v}/truth/state", tn, st)
                    w.write(f"/{v}/imu", tn, {"t": t, "roll": 0.0, "pitch": 0.0, "yaw": 0.0,
                                              "p": 0.0, "q": 0.0, "r": 0.0})  # fmt: skip
                    w.write(f"/{v}/motors", tn, {"t": t, "pulses_us": [1500.0] * 4})
                    n += 4
                if k % 20 == 0:  # 10 Hz telemetry
                    w.write(f"/{v}/autopilot", tn, {"mode": "ARMED", "armed": True})
                    n += 1
            if k % 200 == 0:
                w.event(tn, f"t = {t:.0f} s")
                n += 1
    return n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--out", default="/tmp/quadlink-bench.mcap")
    a = ap.parse_args()
    path = Path(a.out)
    t0 = time.perf_counter()
    n = write_log(path, a.minutes)
    t_write = time.perf_counter() - t0
    print(f"wrote {n} messages, {path.stat().st_size / 1e6:.1f} MB in {t_write:.2f} s")
    t0 = time.perf_counter()
    f = open(path, "rb")  # noqa: SIM115
    r = make_reader(f)
    s = r.get_summary()
    t_open = time.perf_counter() - t0
    assert s is not None
    print(f"open + index (summary, {len(s.chunk_indexes)} chunks): {t_open * 1e3:.1f} ms")
    mid = (s.statistics.message_start_time + s.statistics.message_end_time) // 2  # type: ignore[union-attr]
    t0 = time.perf_counter()
    it = r.iter_messages(starting_at=mid)
    _, _, msg = next(it)
    json.loads(msg.data)
    t_seek = time.perf_counter() - t0
    print(f"seek to the middle ({mid / 1e9:.0f} s) and decode the first message: "
          f"{t_seek * 1e3:.1f} ms")  # fmt: skip
    t0 = time.perf_counter()
    m = sum(1 for _, _, msg in r.iter_messages() if json.loads(msg.data) is not None)
    t_all = time.perf_counter() - t0
    f.close()
    print(f"decode all (indexed reader + json): {m} messages in {t_all:.2f} s "
          f"({m / t_all / 1e3:.0f} k msg/s)")  # fmt: skip
    t0 = time.perf_counter()
    m2 = sum(1 for _ in read_messages(path))
    t_stream = time.perf_counter() - t0
    print(f"decode all (streaming read_messages): {m2} in {t_stream:.2f} s "
          f"(ratio to indexed {t_stream / t_all:.2f})")  # fmt: skip
    t0 = time.perf_counter()
    rep = recover(path, path.with_suffix(".rec.mcap"))
    print(f"recover (full copy) {rep.messages} messages in {time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    main()
