"""Every Foxglove-named channel of real logs against Foxglove's own published JSON Schemas.

The schemas are those of the npm package `@foxglove/schemas` 2.1.0, vendored with their licence
in tests/support/foxglove_schemas/ (see its README). A lockstep emulator log and a ground-station
log (the runtime shell itself, with its journal and writer) are written, every message on a
channel whose schema name starts with `foxglove.` is read back and validated against the
official schema of that name, and against the schema text the channel itself carries.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from mcap.reader import make_reader

from tests.support.paths import ROOT

OFFICIAL = ROOT / "tests" / "support" / "foxglove_schemas"
VERSION = "2.1.0"


@cache
def official_validator(schema_name: str) -> jsonschema.protocols.Validator:
    """The validator of Foxglove's published schema `foxglove.<Name>` (their `$schema`, or Draft
    2020-12: the package's files declare none)."""
    assert schema_name.startswith("foxglove.")
    schema = json.loads((OFFICIAL / f"{schema_name.removeprefix('foxglove.')}.json").read_text())
    assert schema["title"] == schema_name
    cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft202012Validator)
    cls.check_schema(schema)
    return cls(schema)


def check_foxglove_channels(path: Path) -> dict[str, list[dict[str, Any]]]:
    """Every message of every foxglove.* channel of `path`, by topic, each validated against
    the official schema and the channel's own schema text (AssertionError naming the first
    message that fails)."""
    out: dict[str, list[dict[str, Any]]] = {}
    own: dict[int, jsonschema.protocols.Validator] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if schema is None or not schema.name.startswith("foxglove."):
                continue
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            data = json.loads(message.data)
            if schema.id not in own:
                text = json.loads(schema.data)
                cls = jsonschema.validators.validator_for(text, jsonschema.Draft202012Validator)
                own[schema.id] = cls(text)
            for which, v in (
                ("official", official_validator(schema.name)),
                ("own", own[schema.id]),
            ):
                err = jsonschema.exceptions.best_match(v.iter_errors(data))
                assert err is None, (
                    f"{path.name} {channel.topic} @{message.log_time} fails the {which} "
                    f"{schema.name} at {'/'.join(map(str, err.absolute_path))}: {err.message}"
                )
            out.setdefault(channel.topic, []).append(data)
    return out


def test_vendored_schemas_are_the_packages_with_its_licence() -> None:
    readme = (OFFICIAL / "README.md").read_text()
    assert f"@foxglove/schemas` **{VERSION}**" in readme
    assert "MIT License" in (OFFICIAL / "LICENSE").read_text()
    for name in ("FrameTransform", "SceneUpdate", "PoseInFrame", "Log"):
        official_validator(f"foxglove.{name}")


def test_the_official_schemas_catch_what_they_should() -> None:
    """Not vacuous: a float timestamp, an unknown log level and a missing field fail."""
    from groundstation.mcaplog.payloads import log_message
    from groundstation.mcaplog.scene import frame_transform

    tf = frame_transform(5, "quad1/truth", {"x": 0.0, "y": 0.0, "z": 0.0},
                         {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0})  # fmt: skip
    v = official_validator("foxglove.FrameTransform")
    assert v.is_valid(tf)
    assert not v.is_valid(tf | {"timestamp": {"sec": 0.5, "nsec": 0}})
    assert not v.is_valid({k: x for k, x in tf.items() if k != "child_frame_id"})
    log = log_message(5, "hello")
    assert official_validator("foxglove.Log").is_valid(log)
    assert not official_validator("foxglove.Log").is_valid(log | {"level": 7})


@pytest.mark.slow  # a short lockstep flight (~3 s)
def test_lockstep_log_passes_foxglove_schemas(tmp_path: Path) -> None:
    from firmware_emu.scenarios import get_scenario
    from firmware_emu.sim.log import SimLog
    from firmware_emu.sim.runner import SimConfig, run_scenario

    spec = dataclasses.replace(get_scenario("hover"), calibration_s=1.0)
    out = tmp_path / "h.mcap"
    log = SimLog(out, fw_trace=False)
    try:
        run_scenario(spec, SimConfig(seed=1, flight_s=2.0), log=log)
    finally:
        log.close()
    by = check_foxglove_channels(out)
    for topic in ("/quad1/tf/truth", "/quad1/scene/body", "/quad1/scene/setpoint",
                  "/quad1/truth/pose", "/events"):  # fmt: skip
        assert by.get(topic), f"no {topic} in the lockstep log"
    assert len(by["/quad1/tf/truth"]) > 100
    assert "/scene/geofence" not in by  # the emulator knows no geofence


def _runtime(tmp_path: Path, geofence: Any) -> Any:
    from groundstation.runtime.settings import RuntimeSettings
    from groundstation.runtime.shell import Runtime, RuntimeOptions
    from groundstation.runtime.vehicle import VehiclePort
    from groundstation.station.config import default_vehicles

    cfgs = default_vehicles(2)
    opts = RuntimeOptions(
        vehicles=cfgs,
        links=tuple(VehiclePort(c.name, f"loop://{c.name}") for c in cfgs),
        settings=RuntimeSettings(scheduling="normal", geofence=geofence),
        log_path=str(tmp_path / "gs.mcap"),
    )
    return Runtime(opts)


def test_ground_station_log_passes_foxglove_schemas_and_draws_the_geofence(
    tmp_path: Path,
) -> None:
    """The runtime shell's own log (journal, scene, writer) with mocap frames fed to its core."""
    from groundstation.bus import SetTarget
    from groundstation.mocap.frame import MocapFrame
    from groundstation.station.validation import Geofence

    fence = Geofence((-2.0, 2.5), (-1.5, 1.0), (0.0, 2.0))
    rt = _runtime(tmp_path, fence)
    try:
        core = rt.core
        for name in ("quad1", "quad2"):
            core.on_link(0.0, name, "connected", "test")
        for k in range(1, 41):
            t = 0.02 * k
            core.on_mocap(t, "quad1", MocapFrame(t, (0.5, 0.0, 0.0), 0.3))
            core.on_mocap(t, "quad2", MocapFrame(t, (-0.5, 0.5, 0.0), -0.2))
            if k == 20:
                core.handle(t, SetTarget("quad1", (9.0, 0.0, 1.0)))  # refused: an event
            core.tick(t)
            core.service(t)
            rt._publish()
    finally:
        rt.lifecycle.stop("test")
        rt._finish(None)
    by = check_foxglove_channels(rt.log_path)
    for v in ("quad1", "quad2"):
        for s in ("tf/estimate", "scene/body", "scene/setpoint", "mocap/pose"):
            assert by.get(f"/{v}/{s}"), f"no /{v}/{s} in the ground-station log"
        assert by[f"/{v}/tf/estimate"][-1]["child_frame_id"] == f"{v}/estimate"
    assert by["/events"]
    (fence_scene,) = by["/scene/geofence"]  # once: the fence did not change
    (entity,) = fence_scene["entities"]
    assert entity["frame_id"] == "world" and entity["id"] == "geofence"
    (line,) = entity["lines"]
    pts = [(p["x"], p["y"], p["z"]) for p in line["points"]]
    assert line["type"] == 2 and len(pts) == 24  # LINE_LIST: 12 edges
    assert {p[0] for p in pts} == {-2.0, 2.5} and {p[1] for p in pts} == {-1.5, 1.0}
    assert {p[2] for p in pts} == {0.0, 2.0}
    edges = {frozenset(pts[i : i + 2]) for i in range(0, 24, 2)}
    assert len(edges) == 12
    for a, b in map(tuple, edges):
        assert sum(x != y for x, y in zip(a, b, strict=True)) == 1  # along one axis


def _station(t: float, mode: str, z: float) -> dict[str, Any]:
    xyz = lambda v: {"x": v[0], "y": v[1], "z": v[2]}  # noqa: E731
    return {"t": t, "mode": mode, "position_estimate": xyz((0.0, 0.0, z)),
            "velocity_estimate": xyz((0.0, 0.0, 0.0)),
            "position_setpoint": xyz((0.0, 0.0, z)), "sent": True}  # fmt: skip


def test_coupled_stack_is_drawn_while_coupled_then_deleted(tmp_path: Path) -> None:
    from groundstation.mcaplog.writer import LogWriter
    from groundstation.runtime.journal import Journal

    j = Journal()
    j.scene.pairs = (("quad1", "quad2"),)
    j.scene.geofence = ((-3.0, 3.0), (-3.0, 3.0), (0.0, 2.5))
    modes: Mapping[str, tuple[str, str]] = {
        "apart": ("intercept", "hold"), "coupled": ("coupled", "coupled"),
        "landing": ("land", "coupled"),
    }  # fmt: skip
    t = 0.0
    for phase in ("apart", "coupled", "landing"):
        for _ in range(10):
            t += 0.05
            up, lo = modes[phase]
            j.record("/quad1/station", t, _station(t, up, 1.25))
            j.record("/quad2/station", t, _station(t, lo, 1.0))
    j.scene.geofence = ((-3.0, 3.0), (-3.0, 3.0), (0.0, 2.0))  # changed: drawn again
    j.record("/quad1/station", t + 0.05, _station(t + 0.05, "idle", 0.0))
    _, _, records = j.drain()
    path = tmp_path / "gs.mcap"
    with LogWriter(path) as w:
        for r in records:
            w.write(r.topic, round(r.t * 1e9), r.payload)
    by = check_foxglove_channels(path)
    drawn, deleted = by["/quad1/scene/stack"]
    (e,) = drawn["entities"]
    assert e["frame_id"] == "quad1/estimate" and e["frame_locked"] and e["id"] == "quad1/stack"
    (rod,) = e["cylinders"]
    assert rod["size"]["z"] == pytest.approx(0.25) and rod["pose"]["position"]["z"] == -0.125
    assert "quad1 on quad2" in e["texts"][0]["text"]
    assert deleted["entities"] == [] and deleted["deletions"][0]["id"] == "quad1/stack"
    assert deleted["deletions"][0]["type"] == 0  # MATCHING_ID
    stack_t = [r.t for r in records if r.topic == "/quad1/scene/stack"]
    assert stack_t == [pytest.approx(0.55), pytest.approx(1.05)]  # both coupled; one left
    assert "/quad2/scene/stack" not in by
    assert [f["entities"][0]["lines"][0]["points"][-1]["z"] for f in by["/scene/geofence"]] == [
        2.5,
        2.0,
    ]
