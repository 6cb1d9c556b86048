"""groundstation.mcaplog: schemas, topics, writer flushing, reader round trips on real files."""

from __future__ import annotations

import ast
import json
import math
import pathlib
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

import groundstation.mcaplog as pkg
from groundstation.control.highlevel import HighLevelController, HLParams
from groundstation.control.limits import Limits
from groundstation.control.pd import PDGains
from groundstation.control.thrust_map import ThrustMap
from groundstation.mcaplog.errors import McapLogError
from groundstation.mcaplog.payloads import (
    hl_command_from_output,
    pose_in_frame,
    quaternion_from_euler,
    setpoint,
)
from groundstation.mcaplog.reader import read_messages, summary
from groundstation.mcaplog.schemas.registry import SCHEMAS, LogLevel, validation_errors
from groundstation.mcaplog.topics import (
    EVENTS_TOPIC,
    SCENARIO_RESULT_TOPIC,
    UnknownTopicError,
    VehicleTopics,
    schema_for_topic,
    vehicle_topic,
)
from groundstation.mcaplog.writer import LogWriter, encode_json
from tests.support.clock import FakeClock
from tests.support.mcap_samples import SAMPLES, all_topics


def rotation_body_to_inertial(phi: float, theta: float, psi: float) -> np.ndarray:
    """R of THESIS-NOTES §1 (2.1), Z-Y-X Euler."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st_ = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [ct * cp, sf * st_ * cp - cf * sp, cf * st_ * cp + sf * sp],
            [ct * sp, sf * st_ * sp + cf * cp, cf * st_ * sp - sf * cp],
            [-st_, sf * ct, cf * ct],
        ]
    )


def matrix_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def stream_messages(path: pathlib.Path) -> list[tuple[str, dict[str, Any]]]:
    """Read an MCAP that may lack summary and footer with mcap's own StreamReader."""
    out: list[tuple[str, dict[str, Any]]] = []
    channels: dict[int, Channel] = {}
    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f).records:
                if isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    out.append((channels[rec.channel_id].topic, json.loads(rec.data)))
        except EndOfFile:
            pass  # no footer yet: the writer is still open
    return out


# --- schemas and topics ---------------------------------------------------------------------


def test_every_topic_has_a_schema_and_every_schema_a_sample_that_validates() -> None:
    for topic, schema_name in all_topics().items():
        assert schema_for_topic(topic) == schema_name
        assert schema_name in SCHEMAS
    assert set(SAMPLES) == set(SCHEMAS)
    for name, payload in SAMPLES.items():
        assert validation_errors(payload, SCHEMAS[name]) == [], name
        assert SCHEMAS[name]["title"] == name


def test_validator_catches_missing_wrong_and_extra_fields() -> None:
    bad = dict(SAMPLES["quadlink.Setpoint"], seq="twelve", extra=1)
    del bad["roll"]
    errors = validation_errors(bad, SCHEMAS["quadlink.Setpoint"])
    assert any("roll" in e for e in errors)
    assert any("seq" in e for e in errors)
    assert any("extra" in e for e in errors)
    assert validation_errors(True, {"type": "number"})  # a bool is not a number in JSON


def test_topic_helpers() -> None:
    t = VehicleTopics.of("quad2")
    assert t.truth_pose == "/quad2/truth/pose" and t.setpoint == "/quad2/setpoint"
    assert t.hl_command == "/quad2/hl_command" and t.mocap_pose == "/quad2/mocap/pose"
    assert EVENTS_TOPIC == "/events" and SCENARIO_RESULT_TOPIC == "/scenario/result"
    with pytest.raises(UnknownTopicError, match="add new ones"):
        vehicle_topic("quad1", "telemetry")
    with pytest.raises(McapLogError, match="bad vehicle name"):
        vehicle_topic("1quad", "imu")
    for bad in ("/quad1/nope", "quad1/imu", "/imu", "/quad 1/imu", "/events/x"):
        with pytest.raises(UnknownTopicError):
            schema_for_topic(bad)


def test_pose_in_frame_has_the_fields_foxglove_expects() -> None:
    msg = pose_in_frame(3_000_000_123, np.array([1.0, 2.0, 3.0]), 0.0, 0.0, math.pi / 2)
    assert set(msg) == {"timestamp", "frame_id", "pose"}
    assert msg["timestamp"] == {"sec": 3, "nsec": 123}
    assert msg["frame_id"] == "world"
    assert set(msg["pose"]) == {"position", "orientation"}
    assert msg["pose"]["position"] == {"x": 1.0, "y": 2.0, "z": 3.0}
    q = msg["pose"]["orientation"]
    assert set(q) == {"x", "y", "z", "w"}
    assert (q["x"], q["y"]) == (0.0, 0.0)
    assert q["z"] == pytest.approx(math.sqrt(0.5)) and q["w"] == pytest.approx(math.sqrt(0.5))
    assert all(isinstance(v, float) for v in q.values())


@settings(max_examples=200, deadline=None)
@given(
    roll=st.floats(-math.pi, math.pi),
    pitch=st.floats(-1.5, 1.5),
    yaw=st.floats(-math.pi, math.pi),
)
def test_quaternion_from_euler_matches_rotation_matrix(
    roll: float, pitch: float, yaw: float
) -> None:
    q = quaternion_from_euler(roll, pitch, yaw)
    assert math.fsum(c * c for c in q) == pytest.approx(1.0)
    assert q[3] >= 0.0
    np.testing.assert_allclose(
        matrix_from_quaternion(*q), rotation_body_to_inertial(roll, pitch, yaw), atol=1e-12
    )


# --- encoding -------------------------------------------------------------------------------


def test_encoding_is_compact_and_converts_numpy_and_non_finite() -> None:
    payload = {
        "a": np.array([1.0, 2.5]),
        "b": np.float32(0.5),
        "c": np.int64(3),
        "d": np.bool_(True),
        "e": (1, 2),
        "f": math.nan,
        "g": [np.float64(math.inf), 1.0],
    }
    text = encode_json(payload).decode()
    assert " " not in text
    assert json.loads(text) == {
        "a": [1.0, 2.5],
        "b": 0.5,
        "c": 3,
        "d": True,
        "e": [1, 2],
        "f": None,
        "g": [None, 1.0],
    }
    assert encode_json({"x": 1.0}) == b'{"x":1.0}'
    with pytest.raises(TypeError, match="cannot JSON-encode"):
        encode_json({"x": object()})


# --- writer and reader ----------------------------------------------------------------------


def write_every_topic(path: pathlib.Path) -> dict[str, tuple[int, dict[str, Any]]]:
    written: dict[str, tuple[int, dict[str, Any]]] = {}
    with LogWriter(path, validate=True) as w:
        for i, (topic, schema_name) in enumerate(all_topics().items()):
            t_ns = 1_000_000 * (i + 1)
            w.write(topic, t_ns, SAMPLES[schema_name])
            written[topic] = (t_ns, SAMPLES[schema_name])
    return written


def test_round_trip_of_every_schema(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "all.mcap"
    written = write_every_topic(path)
    got = {m.topic: m for m in read_messages(path)}
    assert set(got) == set(written)
    for topic, (t_ns, payload) in written.items():
        m = got[topic]
        assert m.log_time_ns == t_ns
        assert m.data == json.loads(json.dumps(payload))  # tuples become lists, else equal
        assert m.schema_name == schema_for_topic(topic)
    only = list(read_messages(path, topics=["/quad1/imu"]))
    assert [m.topic for m in only] == ["/quad1/imu"]


def test_file_is_a_valid_indexed_mcap_for_the_official_reader(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "all.mcap"
    written = write_every_topic(path)
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "quadlink"
        s = reader.get_summary()
        assert s is not None and s.statistics is not None
        assert s.statistics.message_count == len(written)
        assert s.chunk_indexes and all(ci.compression == "zstd" for ci in s.chunk_indexes)
        for ch in s.channels.values():
            assert ch.schema_id != 0, ch.topic  # every channel has a schema
            schema: Schema = s.schemas[ch.schema_id]
            assert schema.encoding == "jsonschema" and ch.message_encoding == "json"
            assert schema.name == schema_for_topic(ch.topic)
            assert json.loads(schema.data) == SCHEMAS[schema.name]
        n = 0
        for schema_, channel, message in reader.iter_messages():
            assert schema_ is not None
            assert json.loads(message.data) == json.loads(json.dumps(written[channel.topic][1]))
            n += 1
        assert n == len(written)


def test_summary_counts_channels(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "s.mcap"
    with LogWriter(path) as w:
        for k in range(5):
            w.write("/quad1/setpoint", k * 50_000_000, SAMPLES["quadlink.Setpoint"])
        w.event(7, "armed", level=LogLevel.WARNING, name="autopilot")
        w.event(8, "ready")
    s = summary(path)
    assert s.complete and s.profile == "quadlink" and s.message_count == 7
    assert s.counts == {"/quad1/setpoint": 5, "/events": 2}
    assert s.channels["/events"].schema_name == "foxglove.Log"
    assert s.channels["/quad1/setpoint"].first_ns == 0
    assert s.channels["/quad1/setpoint"].last_ns == 200_000_000
    events = [m.data for m in read_messages(path, topics=[EVENTS_TOPIC])]
    assert events[0]["level"] == 3 and events[0]["name"] == "autopilot"
    assert events[1]["level"] == 2 and events[1]["timestamp"] == {"sec": 0, "nsec": 8}


def test_unknown_topic_is_a_clear_error_and_the_log_stays_usable(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "u.mcap"
    with LogWriter(path) as w:
        with pytest.raises(UnknownTopicError, match="unknown topic '/quad1/telemetry'"):
            w.write("/quad1/telemetry", 0, {})
        w.write("/quad1/imu", 1, SAMPLES["quadlink.ImuSample"])
    assert summary(path).counts == {"/quad1/imu": 1}
    with pytest.raises(McapLogError, match="after the log"):
        w.write("/quad1/imu", 2, SAMPLES["quadlink.ImuSample"])


def test_validating_writer_rejects_payloads_that_break_the_schema(tmp_path: pathlib.Path) -> None:
    with LogWriter(tmp_path / "v.mcap", validate=True) as w:
        with pytest.raises(McapLogError, match=r"violates quadlink\.ImuSample"):
            w.write("/quad1/imu", 0, {"roll": 0.0})
        with pytest.raises(McapLogError, match="non-negative int"):
            w.write("/quad1/imu", -1, SAMPLES["quadlink.ImuSample"])


def test_writer_flushes_about_once_per_interval_so_an_open_file_is_readable(
    tmp_path: pathlib.Path,
) -> None:
    path = tmp_path / "live.mcap"
    clock = FakeClock()
    imu = SAMPLES["quadlink.ImuSample"]
    w = LogWriter(path, chunk_size=10 * 1024 * 1024, flush_interval_s=1.0, clock=clock)
    try:
        for k in range(50):  # 0.5 s of 100 Hz samples
            clock.t = k * 0.01
            w.write("/quad1/imu", k * 10_000_000, dict(imu, t=k * 0.01))
        assert stream_messages(path) == []  # still in the in-memory chunk
        assert list(read_messages(path)) == []
        clock.t = 1.0  # the interval elapses; the next write ends the chunk
        w.write("/quad1/imu", 1_000_000_000, dict(imu, t=1.0))
        assert w.flush_count == 1
        live = stream_messages(path)
        assert len(live) == 51 and live[-1] == ("/quad1/imu", dict(imu, t=1.0))
        clock.t = 1.5
        w.event(1_500_000_000, "not yet flushed")
        assert len(stream_messages(path)) == 51  # at most one interval is at risk
        clock.t = 2.0
        assert w.maybe_flush()  # a quiet shell can flush without writing
        s = summary(path)
        assert not s.complete and s.counts == {"/quad1/imu": 51, "/events": 1}
    finally:
        w.close()
    s = summary(path)
    assert s.complete and s.message_count == 52


def test_reader_tolerates_a_file_cut_anywhere(tmp_path: pathlib.Path) -> None:
    """A crash can leave a partial record at the end; we read every complete chunk before it."""
    full = tmp_path / "full.mcap"
    clock = FakeClock()
    with LogWriter(full, flush_interval_s=1.0, clock=clock) as w:
        for k in range(40):
            clock.t = k * 0.25  # a chunk every 4 messages
            w.write("/quad1/motors", k, {"pulses_us": [1100.0 + k] * 4})
    data = full.read_bytes()
    expected = [m.data for m in read_messages(full)]
    assert len(expected) == 40
    cut = tmp_path / "cut.mcap"
    previous = 0
    for n in range(8, len(data), max(1, len(data) // 300)):
        cut.write_bytes(data[:n])
        got = [m.data for m in read_messages(cut)]
        assert got == expected[: len(got)]  # a prefix, never garbage
        assert len(got) >= previous
        previous = len(got)
    assert previous >= 36
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(McapLogError, match="truncated"):
        list(read_messages(cut, allow_truncated=False))


def test_context_manager_closes_the_file_on_error(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "err.mcap"
    with pytest.raises(RuntimeError), LogWriter(path) as w:
        w.event(0, "starting")
        raise RuntimeError("boom")
    assert w.closed and summary(path).complete


def test_hl_controller_output_logs_as_a_valid_hl_command(tmp_path: pathlib.Path) -> None:
    params = HLParams(
        gains=PDGains.uniform(1.0, 1.5),
        mass_kg=0.52,
        thrust_map=ThrustMap.tuned_for_hover(0.52, 1500.0),
        limits=Limits(),
    )
    ctrl = HighLevelController(params)
    out = ctrl.compute((0, 0, 0), (0, 0, 0), 0.3, (5.0, 0.0, 1.0), yaw_sp=0.3)
    path = tmp_path / "hl.mcap"
    with LogWriter(path, validate=True) as w:
        w.write("/quad1/hl_command", 0, hl_command_from_output(out))
        w.write("/quad1/setpoint", 0, setpoint(ctrl.to_setpoint(out, seq=3)))
    (cmd, sp) = [m.data for m in read_messages(path)]
    assert cmd["saturated"]["pitch"] and cmd["thrust_us"] == out.thrust_us
    assert sp["pitch"] == -out.pitch and sp["seq"] == 3


def test_mcaplog_does_not_import_firmware_emu() -> None:
    for path in pathlib.Path(pkg.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert not node.module.startswith("firmware_emu"), path.name
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("firmware_emu") for a in node.names)
