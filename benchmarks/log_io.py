"""Log I/O: write a synthetic 10-minute two-vehicle log at the real rates, on the previous write
path (`LogWriter(backend="mcap")`: stdlib json, mcap's pure-Python record writer) and on the
current one (orjson, `McapRecordWriter`: the same records and values), then time open+index, a
seek to the middle, and decoding it all (the library's indexed reader, our streaming reader on
the library's StreamReader + json, and on the fast parser + orjson), recovery, and the
write-path options (compression, chunk size) on the log's own messages.

Ratios are against the previous path measured in the same run (a shared machine is noisy:
compare ratios, not absolute numbers).

    .venv/bin/python benchmarks/log_io.py [--minutes 10] [--out /tmp/bench.mcap]
"""

from __future__ import annotations

import argparse
import io
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

from mcap.reader import make_reader
from mcap.writer import CompressionType

from groundstation.mcaplog import fastjson
from groundstation.mcaplog.payloads import pose_in_frame
from groundstation.mcaplog.payloads import vehicle_state as vehicle_state_payload
from groundstation.mcaplog.reader import read_messages, summary
from groundstation.mcaplog.records import McapRecordWriter
from groundstation.mcaplog.recover import recover
from groundstation.mcaplog.writer import LogWriter


def write_log(path: Path, minutes: float, backend: Literal["fast", "mcap"] = "fast") -> int:
    sim = [0.0]
    n = 0
    with LogWriter(path, clock=lambda: sim[0], backend=backend) as w:  # a chunk per sim second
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
                    st = vehicle_state_payload(t, p, (0, 0, 0), (0, 0, 0), (0, 0, 0), [800.0] * 4)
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


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def raw_messages(path: Path, limit: int) -> list[tuple[str, int, bytes]]:
    out: list[tuple[str, int, bytes]] = []
    with open(path, "rb") as f:
        for _s, ch, m in make_reader(f).iter_messages(log_time_order=False):
            out.append((ch.topic, m.log_time, m.data))
            if len(out) >= limit:
                break
    return out


def record_writer_options(msgs: list[tuple[str, int, bytes]]) -> None:
    """The record writer alone on already-encoded messages: compression and chunk size."""
    print(f"\nrecord writer options ({len(msgs)} of the log's messages, already encoded):")
    print(f"  {'compression':<11} {'chunk':>7} {'k msg/s':>8} {'MB':>6}")
    for comp in (CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE):
        for chunk in (64 * 1024, 256 * 1024, 1024 * 1024):
            buf = io.BytesIO()
            w = McapRecordWriter(buf, chunk, comp)
            w.start("quadlink", "bench")
            ids: dict[str, int] = {}
            for topic, _t, _d in msgs:
                if topic not in ids:
                    sid = w.register_schema(topic, "jsonschema", b"{}")
                    ids[topic] = w.register_channel(topic, "json", sid)
            add = w.add_message
            t0 = time.perf_counter()
            for seq, (topic, t, data) in enumerate(msgs):
                add(ids[topic], t, data, t, seq)
            w.finish()
            dt = time.perf_counter() - t0
            print(f"  {comp.name:<11} {chunk // 1024:>6}K {len(msgs) / dt / 1e3:8.0f} "
                  f"{len(buf.getvalue()) / 1e6:6.1f}")  # fmt: skip


def encoders(path: Path, limit: int) -> None:
    """JSON alone, on the log's payloads: stdlib json vs orjson, both directions."""
    docs = [json.loads(d) for _t, _n, d in raw_messages(path, limit)]
    blobs = [fastjson.dumps(d) for d in docs]

    def each(fn: Callable[[Any], Any], items: list[Any]) -> float:
        t0 = time.perf_counter()
        for x in items:  # results dropped: no garbage-collector passes over a growing list
            fn(x)
        return time.perf_counter() - t0

    t_std, t_fast = each(fastjson.dumps_stdlib, docs), each(fastjson.dumps, docs)
    t_lstd, t_lfast = each(json.loads, blobs), each(fastjson.loads, blobs)
    n = len(docs)
    print(f"\nJSON alone ({n} payloads): encode stdlib {t_std / n * 1e6:.2f} us, orjson "
          f"{t_fast / n * 1e6:.2f} us ({t_std / t_fast:.1f}x); decode stdlib "
          f"{t_lstd / n * 1e6:.2f} us, orjson {t_lfast / n * 1e6:.2f} us "
          f"({t_lstd / t_lfast:.1f}x)")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--out", default="/tmp/quadlink-bench.mcap")
    a = ap.parse_args()
    path = Path(a.out)
    old_path = path.with_suffix(".old.mcap")

    n_old, t_old = timed(lambda: write_log(old_path, a.minutes, "mcap"))
    n, t_write = timed(lambda: write_log(path, a.minutes, "fast"))
    assert n == n_old
    print(f"write {n} messages, old path (json + mcap writer): {t_old:6.2f} s "
          f"{n / t_old / 1e3:6.0f} k msg/s  {old_path.stat().st_size / 1e6:.1f} MB")  # fmt: skip
    print(f"write {n} messages, new path (orjson + record writer): {t_write:6.2f} s "
          f"{n / t_write / 1e3:6.0f} k msg/s  {path.stat().st_size / 1e6:.1f} MB  "
          f"({t_old / t_write:.1f}x)")  # fmt: skip
    s_old, s_new = summary(old_path), summary(path)
    assert s_old.counts == s_new.counts and s_new.complete, "the two paths disagree"

    t0 = time.perf_counter()
    f = open(path, "rb")  # noqa: SIM115
    r = make_reader(f)
    s = r.get_summary()
    t_open = time.perf_counter() - t0
    assert s is not None and s.statistics is not None
    print(f"open + index (summary, {len(s.chunk_indexes)} chunks): {t_open * 1e3:.1f} ms")
    mid = (s.statistics.message_start_time + s.statistics.message_end_time) // 2
    t0 = time.perf_counter()
    it = r.iter_messages(starting_at=mid)
    _, _, msg = next(it)
    fastjson.loads(msg.data)
    t_seek = time.perf_counter() - t0
    print(f"seek to the middle ({mid / 1e9:.0f} s) and decode the first message: "
          f"{t_seek * 1e3:.1f} ms")  # fmt: skip
    t0 = time.perf_counter()
    m = sum(1 for _, _, msg in r.iter_messages() if json.loads(msg.data) is not None)
    t_all = time.perf_counter() - t0
    f.close()
    print(f"decode all, library indexed reader + json: {m} in {t_all:6.2f} s "
          f"{m / t_all / 1e3:6.0f} k msg/s")  # fmt: skip
    m2, t_stream = timed(lambda: sum(1 for _ in read_messages(path, backend="mcap")))
    print(f"decode all, read_messages old (StreamReader + json): {m2} in {t_stream:6.2f} s "
          f"{m2 / t_stream / 1e3:6.0f} k msg/s")  # fmt: skip
    m3, t_fast = timed(lambda: sum(1 for _ in read_messages(path)))
    print(f"decode all, read_messages new (fast parser + orjson): {m3} in {t_fast:6.2f} s "
          f"{m3 / t_fast / 1e3:6.0f} k msg/s  ({t_stream / t_fast:.1f}x old, "
          f"{t_all / t_fast:.1f}x indexed)")  # fmt: skip
    _, t_sum_old = timed(lambda: summary(path, backend="mcap"))
    _, t_sum = timed(lambda: summary(path))
    print(f"summary (log info): old {t_sum_old:.2f} s, new {t_sum:.2f} s "
          f"({t_sum_old / t_sum:.1f}x)")  # fmt: skip
    t0 = time.perf_counter()
    rep = recover(path, path.with_suffix(".rec.mcap"))
    print(f"recover (full copy) {rep.messages} messages in {time.perf_counter() - t0:.2f} s")

    encoders(path, 100_000)
    record_writer_options(raw_messages(path, 200_000))


if __name__ == "__main__":
    main()
