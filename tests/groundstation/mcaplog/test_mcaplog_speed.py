"""The fast MCAP paths (orjson, McapRecordWriter, the struct-based reader) write and read
exactly what the library paths do. No timing here: benchmarks/log_io.py measures speed."""

from __future__ import annotations

import dataclasses
import io
import json
import math
import pathlib
import random
import struct
from typing import Any

import jsonschema
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from groundstation.mcaplog import fastjson
from groundstation.mcaplog.reader import read_messages, summary
from groundstation.mcaplog.records import McapRecordWriter
from groundstation.mcaplog.schemas.registry import SCHEMAS
from groundstation.mcaplog.writer import LogWriter
from tests.support.clock import FakeClock
from tests.support.mcap_samples import SAMPLES, all_topics

# --- JSON -----------------------------------------------------------------------------------


def test_orjson_is_the_encoder_in_use() -> None:
    assert fastjson.HAVE_ORJSON  # a dependency; without it the stdlib path still works


@dataclasses.dataclass
class _Point:
    x: float


class _MyFloat(float):
    pass


ODD_PAYLOADS: list[Any] = [
    {"x": 1.0, "y": -0.0, "z": 1e-05, "w": 1e16, "v": 5e-324, "u": 1.7976931348623157e308},
    {"nan": math.nan, "inf": [math.inf, -math.inf], "deep": {"a": [{"b": math.nan}]}},
    {"np": np.array([1.0, np.nan, np.inf]), "f32": np.float32(0.1), "f64": np.float64(0.1)},
    {"i": np.int64(-3), "u": np.uint8(7), "b": np.bool_(False), "m": np.array([[1, 2], [3, 4]])},
    {"t": (1, 2.5, "x"), "s": {3, 1, 2}, "fs": frozenset({"b", "a"}), "n": None, "e": []},
    {"big": 2**70, "neg": -(2**64)},  # beyond orjson's 64 bits: the stdlib path
    {"keys": {1: "int key", 2.5: "float key", None: "null key"}},  # non-str keys: stdlib
    {"sub": _MyFloat(1.5)},  # float subclass: stdlib
    {"text": 'é ✈ \u0000 "quoted" \\ back', "lone": "\ud800"},  # lone surrogate: stdlib
    {"level": np.int32(3), "nested": [np.float32(np.nan), np.float64(-np.inf)]},
]


@pytest.mark.parametrize("payload", ODD_PAYLOADS, ids=range(len(ODD_PAYLOADS)))
def test_fast_encoding_parses_to_the_same_values_as_the_stdlib_one(payload: Any) -> None:
    fast, ref = fastjson.dumps(payload), fastjson.dumps_stdlib(payload)
    a, b = json.loads(fast), json.loads(ref)
    assert a == b
    assert json.dumps(a, allow_nan=False) == json.dumps(b, allow_nan=False)  # -0.0, types


def test_non_finite_values_become_null_as_before() -> None:
    data = json.loads(fastjson.dumps({"a": math.nan, "b": [np.inf], "c": np.array([np.nan])}))
    assert data == {"a": None, "b": [None], "c": [None]}


def test_what_json_cannot_encode_is_refused_as_before() -> None:
    for bad in (object(), _Point(1.0), b"bytes", complex(1, 2)):
        with pytest.raises(TypeError):
            fastjson.dumps({"x": bad})
        with pytest.raises(TypeError):
            fastjson.dumps_stdlib({"x": bad})
    with pytest.raises(TypeError, match="cannot JSON-encode"):
        fastjson.dumps({"x": object()})


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_every_finite_float_round_trips_bit_exactly(x: float) -> None:
    back = fastjson.loads(fastjson.dumps({"x": x}))["x"]
    assert struct.pack("<d", back) == struct.pack("<d", x)
    assert back == json.loads(fastjson.dumps_stdlib({"x": x}))["x"]


def test_loads_falls_back_for_what_orjson_rejects() -> None:
    assert math.isnan(fastjson.loads(b'{"x": NaN}')["x"])
    assert fastjson.loads(b'{"x": Infinity}')["x"] == math.inf
    # orjson keeps integers exact up to 64 bits (unsigned too); beyond, it gives a float where
    # json.loads gives an int: no quadlink schema has such integers (log times are in the
    # MCAP record; payload timestamps are sec/nsec)
    big = [2**64 - 1, 2**63 - 1, -(2**63)]
    assert fastjson.loads(json.dumps(big).encode()) == big
    assert fastjson.loads(memoryview(b"[1, 2.5]")) == [1, 2.5]
    with pytest.raises(ValueError):
        fastjson.loads(b'{"x": ')


# --- the record writer ----------------------------------------------------------------------


def _drive(w: Any, rnd: random.Random, n: int = 2000) -> None:
    """The same calls on either writer: metadata, late channels, flushes, times out of order."""
    w.start(profile="quadlink", library="test")
    w.add_metadata("quadlink", {"scenario": "hover", "seed": "1"})
    s1 = w.register_schema("quadlink.A", "jsonschema", b'{"type":"object"}')
    c1 = w.register_channel("/a", "json", s1)
    c2 = 0
    for i in range(n):
        if i == 50:
            s2 = w.register_schema("quadlink.B", "jsonschema", b"{}")
            c2 = w.register_channel("/b", "json", s2, {"k": "v"})
        cid = c2 if c2 and rnd.random() < 0.4 else c1
        t = 10_000 + 1000 * i + rnd.randint(-5000, 5000)
        data = bytes(rnd.randrange(256) for _ in range(rnd.randint(0, 300)))
        w.add_message(channel_id=cid, log_time=t, data=data, publish_time=t + 7, sequence=i)
        if i % 333 == 0:
            w.flush()
    w.finish()


@pytest.mark.parametrize("compression", list(CompressionType))
@pytest.mark.parametrize("chunk_size", [1, 4096, 1 << 20])
def test_record_writer_writes_the_same_bytes_as_the_mcap_library(
    compression: CompressionType, chunk_size: int
) -> None:
    ref, fast = io.BytesIO(), io.BytesIO()
    _drive(Writer(ref, chunk_size=chunk_size, compression=compression), random.Random(7))
    _drive(McapRecordWriter(fast, chunk_size, compression), random.Random(7))
    assert fast.getvalue() == ref.getvalue()


def test_record_writer_with_nothing_written_matches_too() -> None:
    ref, fast = io.BytesIO(), io.BytesIO()
    for w in (Writer(ref), McapRecordWriter(fast)):
        w.start(profile="p", library="l")
        w.finish()
    assert fast.getvalue() == ref.getvalue()


def _write_all(path: pathlib.Path, backend: Any, extra: list[tuple[str, int, Any]]) -> None:
    clock = FakeClock()
    with LogWriter(path, chunk_size=2048, clock=clock, backend=backend, validate=True,
                   metadata={"k": "v"}) as w:  # fmt: skip
        for i, (topic, schema_name) in enumerate(sorted(all_topics().items())):
            clock.t = 0.3 * i  # some timer flushes
            w.write(topic, 1_000 * (i + 1), SAMPLES[schema_name])
        for topic, t_ns, payload in extra:
            w.write(topic, t_ns, payload)
        w.event(99_000, "done")


# payloads with the NaN/None cases the writer supports: NaN/inf become null (where the schema
# allows null), optional fields are left out, numpy values are converted
EXTRA: list[tuple[str, int, Any]] = [
    (
        "/quad1/station",
        50_000,
        dict(SAMPLES["quadlink.StationState"], mocap_age_s=math.nan, gain_stage=None),
    ),
    (
        "/runtime/loop",
        51_000,
        dict(
            SAMPLES["quadlink.LoopStats"],
            period_error_p50_s=math.inf,
            period_error_p99_s=np.float64(np.nan),
            ticks=np.int64(5),
        ),
    ),
    ("/quad1/motors", 52_000, {"t": np.float64(0.25), "pulses_us": np.array([1500.0] * 4)}),
    (
        "/quad1/imu",
        53_000,
        {
            "t": 0.1,
            "roll": -0.0,
            "pitch": 1e-300,
            "yaw": np.float32(0.1),
            "p": 1e-05,
            "q": 1e16,
            "r": -2.5,
        },
    ),
]


def test_new_and_old_write_paths_read_back_identical_and_valid(tmp_path: pathlib.Path) -> None:
    topics = all_topics()
    assert {t for t, _, _ in EXTRA} <= set(topics)
    fast, old = tmp_path / "fast.mcap", tmp_path / "old.mcap"
    _write_all(fast, "fast", EXTRA)
    _write_all(old, "mcap", EXTRA)
    got = {
        (path.name, reader): [
            (m.topic, m.log_time_ns, m.publish_time_ns, m.sequence, m.schema_name, m.data)
            for m in read_messages(path, backend=reader)
        ]
        for path in (fast, old)
        for reader in ("fast", "mcap")
    }
    ref = got[("old.mcap", "mcap")]
    assert len(ref) == len(topics) + len(EXTRA) + 1
    for key, msgs in got.items():
        assert json.dumps(msgs) == json.dumps(ref), key  # same values, -0.0 and types included
    by_time = {t: data for _topic, t, _p, _s, _n, data in ref}
    assert by_time[50_000]["mocap_age_s"] is None and by_time[50_000]["gain_stage"] is None
    assert by_time[51_000]["period_error_p50_s"] is None and by_time[51_000]["ticks"] == 5
    assert by_time[52_000]["pulses_us"] == [1500.0] * 4
    imu = by_time[53_000]
    assert math.copysign(1.0, imu["roll"]) == -1.0 and imu["yaw"] == float(np.float32(0.1))
    for topic, _t, _p, _s, schema_name, data in ref:
        assert schema_name == topics[topic]
        jsonschema.validate(data, SCHEMAS[schema_name])
    # the containers agree record for record (message bytes may spell numbers differently)
    for a, b in ((fast, old),):
        sa, sb = summary(a), summary(b)
        assert sa == sb and sa.complete
        with open(a, "rb") as fa, open(b, "rb") as fb:
            ra, rb = make_reader(fa), make_reader(fb)
            ssa, ssb = ra.get_summary(), rb.get_summary()
            assert ssa is not None and ssb is not None
            assert ssa.statistics == ssb.statistics
            assert ssa.channels == ssb.channels and ssa.schemas == ssb.schemas
            assert ra.get_header() == rb.get_header()
            assert list(ra.iter_metadata()) == list(rb.iter_metadata())


def test_fast_files_read_with_the_official_indexed_reader(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "fast.mcap"
    _write_all(path, "fast", EXTRA)
    with open(path, "rb") as f:
        r = make_reader(f)
        msgs = [(ch.topic, m.log_time, json.loads(m.data)) for _s, ch, m in r.iter_messages()]
    ours = [(m.topic, m.log_time_ns, m.data) for m in read_messages(path)]
    assert sorted(msgs, key=lambda x: x[1]) == sorted(ours, key=lambda x: x[1])


# --- the record reader ----------------------------------------------------------------------


@pytest.mark.slow  # both readers on the file cut at ~400 offsets
def test_fast_reader_matches_the_library_on_a_file_cut_anywhere(tmp_path: pathlib.Path) -> None:
    full = tmp_path / "full.mcap"
    clock = FakeClock()
    with LogWriter(full, flush_interval_s=1.0, clock=clock) as w:
        for k in range(30):
            clock.t = k * 0.34  # a chunk every 3 messages
            w.write("/quad1/motors", k, {"t": k * 0.01, "pulses_us": [1100.0 + k] * 4})
            if k % 10 == 0:
                w.event(k, f"k = {k}")
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    for n in [*range(0, 64), *range(64, len(data), 7), len(data) - 1, len(data)]:
        cut.write_bytes(data[:n])
        fast = [(m.topic, m.log_time_ns, m.data) for m in read_messages(cut)]
        ref = [(m.topic, m.log_time_ns, m.data) for m in read_messages(cut, backend="mcap")]
        assert fast == ref, n
        sf, sr = summary(cut), summary(cut, backend="mcap")
        assert (sf.counts, sf.complete, sf.profile) == (sr.counts, sr.complete, sr.profile), n
        assert bool(sf.tail_error) == bool(sr.tail_error), n


def test_fast_reader_reads_files_of_the_mcap_library_and_topic_filters(
    tmp_path: pathlib.Path,
) -> None:
    path = tmp_path / "lib.mcap"
    with open(path, "wb") as f:  # unchunked messages and an lz4 chunk, as other writers do
        for use_chunking, comp in ((False, CompressionType.NONE), (True, CompressionType.LZ4)):
            f.seek(0)
            f.truncate()
            w = Writer(f, compression=comp, use_chunking=use_chunking)
            w.start(profile="x", library="other")
            sid = w.register_schema("quadlink.ImuSample", "jsonschema", b"{}")
            a = w.register_channel("/quad1/imu", "json", sid)
            b = w.register_channel("/quad2/imu", "json", sid)
            for i in range(20):
                w.add_message(a if i % 2 else b, i, json.dumps({"i": i}).encode(), i, i)
            w.finish()
            f.flush()
            for topics in (None, ["/quad1/imu"], []):
                fast = list(read_messages(path, topics))
                ref = list(read_messages(path, topics, backend="mcap"))
                assert fast == ref
                assert len(fast) == {None: 20, 1: 10, 0: 0}[None if topics is None else len(topics)]
            assert summary(path) == summary(path, backend="mcap")


def test_unknown_backend_is_refused(tmp_path: pathlib.Path) -> None:
    with pytest.raises(ValueError, match="backend"):
        LogWriter(tmp_path / "x.mcap", backend="nope")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="backend"):
        list(read_messages(tmp_path / "x.mcap", backend="nope"))  # type: ignore[arg-type]


# --- payload builders -----------------------------------------------------------------------


def _old_vehicle_state(t: Any, pos: Any, vel: Any, eu: Any, br: Any, ms: Any) -> dict[str, Any]:
    """The builder as it was (float() of every element), the reference for the fast one."""

    def xyz(v: Any) -> dict[str, float]:
        return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}

    return {
        "t": float(t),
        "position": xyz(pos),
        "velocity": xyz(vel),
        "euler": {"roll": float(eu[0]), "pitch": float(eu[1]), "yaw": float(eu[2])},
        "body_rates": {"p": float(br[0]), "q": float(br[1]), "r": float(br[2])},
        "motor_speeds": [float(w) for w in ms],
    }


VECTORS: list[Any] = [
    np.array([0.1, -0.0, 1e-300]),
    np.array([0.1, 0.2, 0.3], dtype=np.float32),
    np.array([1, 2, 3]),
    (0, 1, 2),
    [np.float64(0.5), np.float32(0.25), 3],
    np.arange(16.0)[3:6],
]


@pytest.mark.parametrize("v", VECTORS, ids=range(len(VECTORS)))
def test_payload_builders_give_the_values_they_gave_before(v: Any) -> None:
    from groundstation.mcaplog.payloads import pose_in_frame, quaternion_from_euler, vehicle_state

    got = vehicle_state(np.float64(0.5), v, v, v, v, v)
    ref = _old_vehicle_state(np.float64(0.5), v, v, v, v, v)
    assert json.dumps(got) == json.dumps(ref)
    assert all(type(x) is float for x in got["motor_speeds"])
    pose = pose_in_frame(7, v, *v)
    assert json.dumps(pose["pose"]["position"]) == json.dumps(ref["position"])
    q = quaternion_from_euler(*(float(x) for x in v))
    assert json.dumps(list(pose["pose"]["orientation"].values())) == json.dumps(list(q))
    with pytest.raises(ValueError, match="3 components"):
        pose_in_frame(7, np.zeros(4), 0.0, 0.0, 0.0)


def test_fast_logged_message_is_an_ordinary_logged_message() -> None:
    from groundstation.mcaplog.reader import LoggedMessage, _logged_message

    fields = [f.name for f in dataclasses.fields(LoggedMessage)]
    assert fields == ["topic", "log_time_ns", "data", "schema_name", "publish_time_ns", "sequence"]
    assert not hasattr(LoggedMessage, "__post_init__") and not hasattr(LoggedMessage, "__slots__")
    args = ("/quad1/imu", 5, {"t": 0.5}, "quadlink.ImuSample", 6, 7)
    fast, ref = _logged_message(*args), LoggedMessage(*args)
    assert fast == ref and repr(fast) == repr(ref) and vars(fast) == vars(ref)
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.topic = "/other"  # type: ignore[misc]
