"""What the lockstep runner logs, mapped onto the MCAP topics of groundstation.mcaplog.

A thin shell over `LogWriter`: it turns the runner's objects into payloads. Simulated time
in seconds becomes integer nanoseconds of log time.

Foxglove's 3D scene (`groundstation.mcaplog.scene`): every truth sample also gives the transform
world → `<vehicle>/truth`; the body (arms and rotor discs where `VehicleParams.rotors` puts them,
`PROP_RADIUS_M`) is drawn once in that frame; the lockstep station's set point is a marker.

The firmware boundary (`fw_setup` once, `fw_trace` every 200 Hz tick: bytes in after the link
model, reply bytes, IMU sample, ESC pulses) makes a log replayable by `firmware-emu replay`,
lockstep and serve alike. ``fw_trace=False`` leaves it out (smaller, slightly faster logs).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

from firmware_emu.autopilot.comms import Firmware
from firmware_emu.physics.dynamics import N_RIGID
from firmware_emu.physics.imu import ImuSample
from firmware_emu.physics.vehicles import VehicleParams
from firmware_emu.scenarios.base import ScenarioResult
from firmware_emu.sim.trace import setup_payload, trace_payload
from firmware_emu.sim.world import SimVehicle
from groundstation.mcaplog import payloads, scene
from groundstation.mcaplog.payloads import log_time_ns
from groundstation.mcaplog.schemas.registry import LogLevel
from groundstation.mcaplog.topics import SCENARIO_RESULT_TOPIC, VehicleTopics
from groundstation.mcaplog.writer import DEFAULT_CHUNK_SIZE, DEFAULT_FLUSH_INTERVAL_S, LogWriter
from groundstation.mocap.frame import MocapFrame
from groundstation.station.types import StationTick


def _plain(obj: Any) -> Any:
    """A payload of plain values: enums by name (int-valued) or value, dataclasses as dicts of
    their fields in order, tuples as lists. The field names of each class are looked up once
    (`_field_names`): ~10x cheaper than `dataclasses.fields` on every record, the same dict."""
    tp = type(obj)
    if tp is float or tp is int or tp is bool or tp is str or obj is None:
        return obj
    if isinstance(obj, enum.Enum):
        return obj.name if isinstance(obj.value, int) else obj.value
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    names = _field_names(tp)
    if names is not None:
        return {n: _plain(getattr(obj, n)) for n in names}
    return obj


_FIELDS: dict[type, tuple[str, ...] | None] = {}


def _field_names(tp: type) -> tuple[str, ...] | None:
    """The field names of dataclass ``tp`` (None if it is not one), cached per class."""
    try:
        return _FIELDS[tp]
    except KeyError:
        names = None
        if dataclasses.is_dataclass(tp):
            names = tuple(f.name for f in dataclasses.fields(tp))
        _FIELDS[tp] = names
        return names


# Propeller radius by parameter set [m]: the HORC 250's 5-inch props (thesis ch. 4.1, the
# k_torque note in physics/vehicles.py); other sets get a disc of 40 % of their arm.
PROP_RADIUS_M = {"horc250": 0.0635}
SETPOINT_MARKER_PERIOD_S = 0.1  # the set point marker is written at most at 10 Hz ...
SETPOINT_MARKER_REFRESH_S = 1.0  # ... when it moves, and once a second when it does not


def body_geometry(params: VehicleParams) -> scene.BodyGeometry:
    """What the 3D view draws of `params`: its rotors' hubs, its propeller radius."""
    radius = PROP_RADIUS_M.get(params.name, 0.4 * params.arm_length_m)
    hubs = tuple((float(r.position_m[0]), float(r.position_m[1])) for r in params.rotors)
    return scene.BodyGeometry(hubs, radius, source=f"firmware_emu.physics.vehicles {params.name}")


def wire_number(x: float) -> float | str:
    """A result number for JSON: non-finite ones as "inf", "-inf" or "nan" (a step that never
    settled, a leg not reached), which JSON cannot carry and would otherwise log as null."""
    return x if math.isfinite(x) else str(float(x))


class SimLog:
    """Every record a lockstep run produces, into one MCAP file."""

    def __init__(
        self,
        path: Path,
        metadata: dict[str, str] | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
        opener: Callable[[Path], IO[bytes]] | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        fw_trace: bool = True,
        background: bool = True,
        flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
    ) -> None:
        """``clock`` decides when the writer ends a chunk (every ``flush_interval_s`` of it),
        ``chunk_size`` when a write does; ``opener`` opens the file (a real-time shell passes
        a background-thread file, see `ServeLog`); ``background``: chunks are compressed on a
        worker thread (`LogWriter`; the same bytes, the loop does not wait for zstd)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.writer = LogWriter(path, chunk_size=chunk_size, metadata=metadata, clock=clock,
                                opener=opener, background=background,
                                flush_interval_s=flush_interval_s)  # fmt: skip
        self._topics: dict[str, VehicleTopics] = {}
        self.record_fw_trace = fw_trace
        self._frames: dict[str, str] = {}  # vehicle → its truth frame, once its body is drawn
        self._setpoints: dict[str, tuple[float, list[float]]] = {}  # last marker: t, position

    def topics(self, name: str) -> VehicleTopics:
        t = self._topics.get(name)
        if t is None:
            t = self._topics[name] = VehicleTopics.of(name)
        return t

    def event(self, t: float, message: str, level: LogLevel = LogLevel.INFO) -> None:
        self.writer.event(log_time_ns(t), message, level)

    def vehicle_sample(self, t: float, name: str, v: SimVehicle) -> None:
        """Truth pose, its transform, the truth state, the IMU sample and the pulses at ``t``.

        The payloads are those of `payloads.pose_in_frame`, `scene.frame_transform_from_pose`
        and `payloads.vehicle_state`, built from one ``tolist()`` of the state (the floats
        those builders take element by element); tests/firmware_emu/sim/test_log_records.py
        holds them equal."""
        tp = self._topics.get(name) or self.topics(name)
        ys = v.state.tolist()
        tn = round(t * 1e9)  # = log_time_ns(t) and payloads.timestamp(tn), inline
        if tn < 0:
            tn = 0
        write = self.writer.write
        stamp = {"sec": tn // 1_000_000_000, "nsec": tn % 1_000_000_000}
        qx, qy, qz, qw = payloads.quaternion_from_euler(ys[6], ys[7], ys[8])
        position = {"x": ys[0], "y": ys[1], "z": ys[2]}
        orientation = {"x": qx, "y": qy, "z": qz, "w": qw}
        pose = {"position": position, "orientation": orientation}
        write(tp.truth_pose, tn, {"timestamp": stamp, "frame_id": "world", "pose": pose})
        frame = self._frames.get(name)
        if frame is None:
            frame = self._frames[name] = scene.truth_frame(name)
            body = scene.body_scene(tn, frame, body_geometry(v.bare_params or v.params),
                                    label=f"{name} (truth)")  # fmt: skip
            write(tp.scene_body, tn, body)
        write(tp.tf_truth, tn, {"timestamp": stamp, "parent_frame_id": "world",
                                "child_frame_id": frame, "translation": position,
                                "rotation": orientation})  # fmt: skip
        write(
            tp.truth_state,
            tn,
            {
                "t": float(t),
                "position": position,
                "velocity": {"x": ys[3], "y": ys[4], "z": ys[5]},
                "euler": {"roll": ys[6], "pitch": ys[7], "yaw": ys[8]},
                "body_rates": {"p": ys[9], "q": ys[10], "r": ys[11]},
                "motor_speeds": ys[N_RIGID:],
            },
        )
        s = v.last_imu
        if s is not None:
            write(tp.imu, tn, {"t": s.t, "roll": s.roll, "pitch": s.pitch, "yaw": s.yaw,
                               "p": s.p, "q": s.q, "r": s.r})  # fmt: skip
        write(tp.motors, tn, {"t": t, "pulses_us": list(v.pulses_us)})

    def fw_setup(self, t: float, name: str, fw: Firmware) -> None:
        """How the firmware twin was built (for `firmware-emu replay`)."""
        if self.record_fw_trace:
            self.writer.write(self.topics(name).fw_config, log_time_ns(t), setup_payload(name, fw))

    def fw_trace(
        self,
        t: float,
        name: str,
        rx: bytes,
        reply: bytes,
        imu: ImuSample | None,
        pulses: Sequence[float],
    ) -> None:
        """The firmware boundary of the tick that started at ``t``: bytes in (after the link
        model), their reply, the IMU sample in and the pulses out."""
        if self.record_fw_trace:
            tp = self._topics.get(name) or self.topics(name)
            tn = round(t * 1e9)  # = log_time_ns(t), inline
            self.writer.write(tp.fw_trace, tn if tn > 0 else 0,
                              trace_payload(t, rx, reply, imu, pulses))  # fmt: skip

    def hl_tick(
        self, t: float, name: str, frame: MocapFrame | None, tick: StationTick, sent: bool = True
    ) -> None:
        """One station tick; ``frame`` None while motion capture misses the body (a dropout);
        the set point is logged if it was ``sent`` (not while a dropout has stopped them)."""
        tp = self.topics(name)
        tn = log_time_ns(t)
        if frame is not None:
            self.writer.write(tp.mocap_pose, tn, payloads.pose_in_frame(tn, frame.position, 0, 0,
                                                                        frame.yaw))  # fmt: skip
        if tick.hl is not None:
            self.writer.write(tp.hl_command, tn, payloads.hl_command_from_output(tick.hl))
            self._setpoint_marker(t, name, tick.hl.pos_sp)
        if sent:
            self.writer.write(tp.setpoint, tn, payloads.setpoint(tick.setpoint))

    def _setpoint_marker(self, t: float, name: str, pos_sp: Sequence[float]) -> None:
        sp = [float(pos_sp[0]), float(pos_sp[1]), float(pos_sp[2])]
        last = self._setpoints.get(name)
        if last is not None:
            dt = t - last[0]
            moved = last[1] != sp and dt >= SETPOINT_MARKER_PERIOD_S
            if not moved and dt < SETPOINT_MARKER_REFRESH_S:
                return
        self._setpoints[name] = (t, sp)
        tn = log_time_ns(t)
        position = {"x": sp[0], "y": sp[1], "z": sp[2]}
        self.writer.write(
            self.topics(name).scene_setpoint, tn, scene.setpoint_scene(tn, name, position)
        )

    def autopilot_status(self, t: float, name: str, status: object) -> None:
        self.writer.write(self.topics(name).autopilot, log_time_ns(t), _plain(status))

    def result(self, t: float, result: ScenarioResult) -> None:
        self.writer.write(
            SCENARIO_RESULT_TOPIC,
            log_time_ns(t),
            {
                "name": result.name,
                "seed": result.seed,
                "passed": result.passed,
                "metrics": {k: wire_number(v) for k, v in result.metrics.items()},
                "criteria": [
                    {
                        "name": c.name,
                        "value": wire_number(c.value),
                        "limit": c.limit,
                        "op": c.op,
                        "ok": c.ok,
                    }
                    for c in result.criteria
                ],
            },
        )

    def close(self) -> None:
        self.writer.close()
