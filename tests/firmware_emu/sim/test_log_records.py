"""SimLog's cheaper records: the bytes the payload builders of groundstation.mcaplog would give.

`SimLog.vehicle_sample` builds its truth pose, transform and state from one ``tolist()`` of the
state, and `_plain` looks dataclass fields up once per class; both must write what the builders
(`payloads.pose_in_frame`, `scene.frame_transform_from_pose`, `payloads.vehicle_state`) and the
plain `dataclasses.fields` recursion write, byte for byte, read back from a real MCAP file.
"""

from __future__ import annotations

import dataclasses
import enum
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader

from firmware_emu.physics.dynamics import N_RIGID
from firmware_emu.physics.vehicles import HORC250
from firmware_emu.sim.log import SimLog, _plain
from firmware_emu.sim.world import World
from groundstation.mcaplog import fastjson, payloads, scene
from groundstation.mcaplog.payloads import log_time_ns
from groundstation.mcaplog.topics import VehicleTopics


def _reference_plain(obj: Any) -> Any:
    """`_plain` as it was: `dataclasses.fields` on every record."""
    if isinstance(obj, enum.Enum):
        return obj.name if isinstance(obj.value, int) else obj.value
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _reference_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, list | tuple):
        return [_reference_plain(v) for v in obj]
    return obj


def _read(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    with path.open("rb") as f:
        for _s, ch, msg in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(ch.topic, []).append((msg.log_time, msg.data))
    return out


def test_vehicle_samples_and_status_are_the_builders_bytes(tmp_path: Path) -> None:
    world = World(rng=np.random.default_rng(4))
    v = world.add_vehicle("quad1", HORC250, position=(0.3, -0.2, 0.0), yaw=0.4)
    log = SimLog(tmp_path / "r.mcap")
    expected: dict[str, list[bytes]] = {}
    tp = VehicleTopics.of("quad1")
    frame = scene.truth_frame("quad1")
    statuses = []
    for k in range(40):
        world.step()
        # a state with every component non-zero (as in flight), then the world's own
        v.plant.state = v.plant.state + np.linspace(0.01, 0.16, N_RIGID + 4) * (k % 3)
        t = world.t
        log.vehicle_sample(t, "quad1", v)
        status = v.onboard.status(t)
        log.autopilot_status(t, "quad1", status)
        statuses.append(status)
        y, tn = v.state, log_time_ns(t)
        pose = payloads.pose_in_frame(tn, y[0:3], *y[6:9])
        state = payloads.vehicle_state(t, y[0:3], y[3:6], y[6:9], y[9:12], y[N_RIGID:])
        s = v.last_imu
        assert s is not None
        imu = {"t": s.t, "roll": s.roll, "pitch": s.pitch, "yaw": s.yaw, "p": s.p, "q": s.q,
               "r": s.r}  # fmt: skip
        for topic, payload in (
            (tp.truth_pose, pose),
            (tp.tf_truth, scene.frame_transform_from_pose(tn, frame, pose)),
            (tp.truth_state, state),
            (tp.imu, imu),
            (tp.motors, {"t": t, "pulses_us": list(v.pulses_us)}),
            (tp.autopilot, _reference_plain(status)),
        ):
            expected.setdefault(topic, []).append(fastjson.dumps(payload))
    log.close()
    got = _read(tmp_path / "r.mcap")
    for topic, datas in expected.items():
        assert [d for _t, d in got[topic]] == datas, topic
    assert len(got[tp.scene_body]) == 1  # the body is drawn once
    assert _plain(statuses[-1]) == _reference_plain(statuses[-1])
    assert _plain([statuses[0], (1, 2.5)]) == _reference_plain([statuses[0], (1, 2.5)])
