"""Every schema is valid JSON Schema; channels with Foxglove well-known names carry its fields."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from mcap.reader import make_reader

from groundstation.mcaplog.payloads import log_message, pose_in_frame
from groundstation.mcaplog.schemas.registry import SCHEMAS, schema_bytes
from groundstation.mcaplog.topics import GLOBAL_TOPICS, VEHICLE_STREAMS
from groundstation.mcaplog.writer import LogWriter
from tests.support.mcap_samples import SAMPLES

# Foxglove's message definitions (docs.foxglove.dev/docs/visualization/message-schemas):
# the fields a panel needs, nested.
FOXGLOVE: dict[str, dict[str, Any]] = {
    "foxglove.PoseInFrame": {
        "timestamp": {"sec": None, "nsec": None},
        "frame_id": None,
        "pose": {
            "position": {"x": None, "y": None, "z": None},
            "orientation": {"x": None, "y": None, "z": None, "w": None},
        },
    },
    "foxglove.FrameTransform": {
        "timestamp": {"sec": None, "nsec": None},
        "parent_frame_id": None,
        "child_frame_id": None,
        "translation": {"x": None, "y": None, "z": None},
        "rotation": {"x": None, "y": None, "z": None, "w": None},
    },
    "foxglove.SceneUpdate": {"deletions": None, "entities": None},  # the rest: test_foxglove_scene
    "foxglove.Log": {
        "timestamp": {"sec": None, "nsec": None},
        "level": None,
        "message": None,
        "name": None,
        "file": None,
        "line": None,
    },
}


@pytest.mark.parametrize("name", sorted(SCHEMAS))
def test_schema_is_valid_json_schema(name: str) -> None:
    schema = json.loads(schema_bytes(name))
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(SAMPLES[name], schema, cls=jsonschema.Draft202012Validator)


def _has_fields(schema: dict[str, Any], fields: dict[str, Any], path: str) -> None:
    props = schema.get("properties", {})
    for key, sub in fields.items():
        assert key in props, f"{path}.{key} missing"
        assert key in schema.get("required", []), f"{path}.{key} not required"
        if sub is not None:
            assert props[key]["type"] == "object", f"{path}.{key} is not an object"
            _has_fields(props[key], sub, f"{path}.{key}")


def test_every_foxglove_named_channel_carries_the_fields_foxglove_expects() -> None:
    used = set(VEHICLE_STREAMS.values()) | set(GLOBAL_TOPICS.values())
    foxglove = {n for n in used if n.startswith("foxglove.")}
    assert foxglove <= set(FOXGLOVE), f"add the expected fields of {foxglove - set(FOXGLOVE)}"
    for name in foxglove:
        _has_fields(SCHEMAS[name], FOXGLOVE[name], name)
    # Foxglove's numeric types: timestamps are integers, the log level an enum of ints
    ts = SCHEMAS["foxglove.Log"]["properties"]["timestamp"]["properties"]
    assert ts["sec"]["type"] == ts["nsec"]["type"] == "integer"


def test_written_file_declares_jsonschema_and_payloads_validate(tmp_path: Path) -> None:
    path = tmp_path / "f.mcap"
    with LogWriter(path) as w:
        w.write("/quad1/truth/pose", 1_000, pose_in_frame(1_000, (1.0, 2.0, 3.0), 0.1, 0.2, 0.3))
        w.write("/events", 2_000, log_message(2_000, "hello"))
    with open(path, "rb") as f:
        r = make_reader(f)
        s = r.get_summary()
        assert s is not None
        for sch in s.schemas.values():
            assert sch.encoding == "jsonschema"
        for ch in s.channels.values():
            assert ch.message_encoding == "json"
        for schema, _, msg in r.iter_messages():
            assert schema is not None
            jsonschema.validate(json.loads(msg.data), json.loads(schema.data))


def test_foxglove_time_written_and_read_back() -> None:
    from groundstation.mcaplog.payloads import timestamp, timestamp_s

    for t_ns in (0, 1, 999_999_999, 1_000_000_000, 12_345_678_901_234):
        stamp = timestamp(t_ns)
        assert 0 <= stamp["nsec"] < 1_000_000_000
        assert timestamp_s(stamp) == pytest.approx(t_ns / 1e9, abs=1e-9)
    pose = pose_in_frame(2_500_000_000, (0.0, 0.0, 1.0), 0.0, 0.0, 0.0)
    assert timestamp_s(pose["timestamp"]) == 2.5
    assert timestamp_s(None) is None and timestamp_s({"nsec": 5}) is None
