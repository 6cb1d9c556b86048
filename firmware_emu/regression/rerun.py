"""`firmware-emu replay LOG.mcap`: a recorded run as a bit-exact regression test of the firmware.

The emulator (`firmware-emu serve`) and the lockstep runner (`firmware-emu sim --out`, via
`SimLog`) record the firmware boundary of every 200 Hz tick (`/<vehicle>/fw/trace`): the
bytes `Firmware.receive` got after the link model, the `ImuSample` `Autopilot.step` got, and
what they produced (reply bytes, ESC pulses); `/<vehicle>/fw/config` says how the twin was
built. Replay rebuilds the twin from that config (optionally with `--override field=value`,
e.g. a changed gain), feeds the recorded inputs in lockstep with the recorded clock and
compares every output with the recorded one; the first mismatch is reported. Floats travel
as JSON (shortest round-trip repr), so "equal" means bit-identical.

`record_lockstep` is a small driver of its own (World + Firmware + a scripted ground station
sending v2 set points and ARM, no link model) that writes the same two streams: a recorded
run without ptys, for tests.
"""

from __future__ import annotations

import ast
import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.comms import Firmware, FirmwareConfig
from firmware_emu.autopilot.params import AutopilotParams, autopilot_params_for
from firmware_emu.physics.imu import ImuSample
from firmware_emu.physics.vehicles import HORC250
from firmware_emu.regression.errors import ReplayError
from firmware_emu.sim.trace import setup_payload, trace_payload
from firmware_emu.sim.world import World, WorldConfig
from groundstation.mcaplog.reader import read_messages
from groundstation.mcaplog.topics import VehicleTopics
from groundstation.mcaplog.writer import LogWriter


# -- rebuilding the twin ----------------------------------------------------------------------
def _tuples(v: Any) -> Any:
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def parse_overrides(items: Iterable[str]) -> dict[str, Any]:
    """`["rate_p_us=20,20,70", "calibration_delay_s=1"]` → field values (tuples for lists)."""
    fields = {f.name for f in dataclasses.fields(AutopilotParams)}
    out: dict[str, Any] = {}
    for it in items:
        name, sep, text = it.partition("=")
        if not sep or name not in fields:
            raise ReplayError(
                f"--override must be FIELD=VALUE with FIELD an AutopilotParams field "
                f"({', '.join(sorted(fields))}); got {it!r}"
            )
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            raise ReplayError(f"--override {name}: {text!r} is not a number or tuple") from None
        out[name] = _tuples(list(value)) if isinstance(value, tuple | list) else value
    return out


def build_firmware(
    setup: Mapping[str, Any], overrides: Mapping[str, Any] | None = None
) -> Firmware:
    """The firmware twin described by a `fw/config` record, with field overrides."""
    ap_fields = {k: _tuples(v) for k, v in setup["autopilot"].items()}
    ap_fields.update(overrides or {})
    try:
        params = AutopilotParams(**ap_fields)
    except TypeError as e:
        raise ReplayError(f"cannot rebuild AutopilotParams from the log: {e}") from None
    ap = Autopilot(params, t_boot=float(setup["t_boot"]))
    fw = dict(setup["firmware"])
    if fw.pop("authenticated", False):
        raise ReplayError(
            "this vehicle took authenticated frames: its log has no key (keys never reach a "
            "log), so its twin cannot be rebuilt from the log alone"
        )
    return Firmware(ap, FirmwareConfig(**fw))


# -- the regression core ----------------------------------------------------------------------
@dataclass(frozen=True)
class Divergence:
    tick: int
    t: float
    output: str  # "reply" or "pulses_us"
    recorded: Any
    replayed: Any

    def describe(self) -> str:
        return (
            f"first divergence at tick {self.tick} (t = {self.t:.3f} s) in {self.output}: "
            f"recorded {self.recorded}, replayed {self.replayed}"
        )


@dataclass(frozen=True)
class ReplayResult:
    vehicle: str
    ticks: int
    divergence: Divergence | None

    @property
    def ok(self) -> bool:
        return self.divergence is None


def replay_trace(
    vehicle: str,
    setup: Mapping[str, Any],
    records: Iterable[Mapping[str, Any]],
    overrides: Mapping[str, Any] | None = None,
) -> ReplayResult:
    """Feed recorded inputs to a rebuilt twin; stop at the first output that differs."""
    fw = build_firmware(setup, overrides)
    n = 0
    for n, rec in enumerate(records, start=1):
        t = float(rec["t"])
        reply = fw.receive(t, bytes.fromhex(rec["rx"])) + fw.outgoing(t)
        if reply.hex() != rec["reply"]:
            return ReplayResult(vehicle, n, Divergence(n, t, "reply", rec["reply"], reply.hex()))
        if not rec["imu"]:
            continue
        pulses = [float(p) for p in fw.autopilot.step(t, ImuSample(*rec["imu"]))]
        if pulses != rec["pulses_us"]:
            return ReplayResult(vehicle, n, Divergence(n, t, "pulses_us", rec["pulses_us"], pulses))
    return ReplayResult(vehicle, n, None)


def replay_log(
    path: str | Path,
    vehicles: Sequence[str] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> list[ReplayResult]:
    """Replay every vehicle (or those named) that has a firmware trace in the log."""
    setups: dict[str, dict[str, Any]] = {}
    for m in read_messages(path):
        if m.topic.endswith("/fw/config"):
            setups[m.data["vehicle"]] = m.data
    if not setups:
        raise ReplayError(
            f"{path} has no /<vehicle>/fw/config: record it with `firmware-emu serve` or "
            "`firmware-emu sim --out` (both write the firmware trace) or record_lockstep"
        )
    names = list(vehicles) if vehicles else sorted(setups)
    missing = set(names) - set(setups)
    if missing:
        raise ReplayError(f"no firmware trace for {', '.join(sorted(missing))} in {path}")
    out = []
    for name in names:
        topic = VehicleTopics.of(name).fw_trace
        recs = (m.data for m in read_messages(path, [topic]))
        out.append(replay_trace(name, setups[name], recs, overrides))
    return out


# -- a lockstep recording driver --------------------------------------------------------------
def record_lockstep(
    path: str | Path,
    duration_s: float = 4.5,
    calibration_s: float = 1.0,
    seed: int = 0,
    name: str = "quad1",
) -> int:
    """Fly one vehicle in lockstep (no ptys, no link model): idle set points, ARM after the
    calibration, then a thrust step and a roll/pitch wobble at 20 Hz. Writes fw/config and
    fw/trace; returns the number of ticks."""
    from groundstation.protocol import v2
    from groundstation.protocol.messages import Command, CommandKind, Setpoint

    world = World(WorldConfig(), np.random.default_rng(seed))
    ap = autopilot_params_for(HORC250, calibration_delay_s=calibration_s)
    v = world.add_vehicle(name, HORC250, (0.0, 0.0, 0.0), 0.0, None, ap)
    fw = Firmware(v.autopilot, FirmwareConfig(protocol="v2"))
    tp = VehicleTopics.of(name)
    ticks = round(duration_s / world.config.ll_dt)
    seq = 0
    t_arm = calibration_s + ap.calibration_window_s + 0.3  # the LED is off by then
    with LogWriter(
        path, metadata={"source": "firmware_emu.regression.rerun.record_lockstep"}
    ) as log:
        log.write(tp.fw_config, 0, setup_payload(name, fw))
        for k in range(ticks):
            t = world.t
            rx = b""
            if k % 10 == 0:  # 20 Hz ground station
                seq += 1
                armed = t > t_arm
                thrust = 1500.0 if t > t_arm + 0.2 else 1100.0
                wob = 0.05 * math.sin(2.0 * t) if armed else 0.0
                rx = v2.encode(Setpoint(wob, -wob, 0.0, thrust, 0.0, seq=seq))
            if k == round(t_arm / world.config.ll_dt):
                rx += v2.encode(Command(CommandKind.ARM, seq=1))
            reply = fw.receive(t, rx) + fw.outgoing(t)
            world.step()
            log.write(tp.fw_trace, round(t * 1e9), trace_payload(t, rx, reply, v.last_imu,
                                                                  v.pulses_us))  # fmt: skip
    return ticks


def report_lines(results: Sequence[ReplayResult]) -> list[str]:
    lines = []
    for r in results:
        if r.ok:
            lines.append(f"{r.vehicle}: {r.ticks} ticks replayed, bit-exact")
        else:
            assert r.divergence is not None
            lines.append(f"{r.vehicle}: {r.divergence.describe()}")
    return lines
