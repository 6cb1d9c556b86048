"""The runtime's decisions, pure: operator requests, link bytes and motion capture in; bytes to
send, events, answers, log records and UI snapshots out. Time is an argument everywhere.

    handle(t, request) ─► validation, mode changes, commands (acknowledged, retried)
    on_rx(t, vehicle, bytes) ─► telemetry, acks, heartbeats; latency (runtime_downlink.py)
    on_mocap(t, vehicle, frame), on_link(t, vehicle, state, detail)
    tick(t) ─► Fleet.tick (every vehicle's high-level step) ─► set point frames
    take_output(t, vehicle) → bytes for the port;  drain() → events, results, log records

The shell (`groundstation.runtime.shell`) owns the clock, the ports, the UDP socket, the log file
and
the pipe to the UI; it calls these methods and moves bytes. Safety policy lives here:

- a set point is refused (nothing sent) if it is not finite, outside the geofence or below
  the ground, if the vehicle is not armed (v2), or without motion capture of it;
- arm/calibrate only from the station's idle mode (idle pulse); idle and disarm are refused
  while the vehicle flies (use land, or kill); kill is never refused and goes out at once;
- when the vehicle reports itself disarmed (failsafe, reboot, kill) the station goes idle;
- motion capture older than `mocap_timeout_s` in flight stops the set points: the vehicle's
  own link-loss failsafe (level and descend, then motors off) takes over.
"""

from __future__ import annotations

from typing import Any

from groundstation.bus import EventRecord, RequestResult, Snapshot
from groundstation.mcaplog.payloads import (
    hl_command_from_output,
    log_message,
    pose_in_frame,
    setpoint,
)
from groundstation.mcaplog.schemas.registry import LogLevel
from groundstation.mcaplog.topics import EVENTS_TOPIC, LOOP_TOPIC
from groundstation.mocap.frame import MocapFrame
from groundstation.protocol import v2
from groundstation.protocol.messages import CommandKind, Heartbeat
from groundstation.runtime.downlink import Downlink
from groundstation.runtime.links import CONNECTED, LOST
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.vehicle import (
    LogRecord,
    PendingRequest,
    VehiclePort,
    VehicleState,
    link_stats,
    ns,
    raw_payload,
    station_payload,
    vehicle_view,
)
from groundstation.scenarios.catalogue import LIVE_SCENARIOS
from groundstation.scenarios.pair import PairConfig
from groundstation.scenarios.runner import ScenarioRun
from groundstation.station.config import VehicleConfig
from groundstation.station.errors import ValidationError
from groundstation.station.fleet import Fleet
from groundstation.station.types import StationMode
from groundstation.station.vehicle import VehicleStation

_LEVELS = {"info": LogLevel.INFO, "warning": LogLevel.WARNING, "error": LogLevel.ERROR}


class StationCore(Downlink):
    """The ground station's runtime logic for a set of vehicles (see the module docstring)."""

    def __init__(
        self,
        vehicles: tuple[VehicleConfig, ...],
        links: tuple[VehiclePort, ...],
        settings: RuntimeSettings | None = None,
        pair: PairConfig | None = None,
    ) -> None:
        self.settings = settings or RuntimeSettings()
        self.pair = pair
        self.scenario: ScenarioRun | None = None
        if pair is not None:
            names = {v.name for v in vehicles}
            if not {pair.upper, pair.lower} <= names:
                raise ValueError(
                    f"pair {pair.upper}:{pair.lower} names vehicles the station does not have "
                    f"({', '.join(sorted(names))})"
                )
            vehicles = tuple(pair.vehicle_config(c) for c in vehicles)
        by_name = {lk.name: lk for lk in links}
        missing = [v.name for v in vehicles if v.name not in by_name]
        if missing:
            raise ValueError(f"no link given for {', '.join(missing)}")
        self.v: dict[str, VehicleState] = {
            c.name: VehicleState(c, by_name[c.name], self.settings) for c in vehicles
        }
        self.fleet = Fleet(
            {
                c.name: VehicleStation(
                    c.name,
                    c.hl_params(),
                    c.station_config() if pair is None else pair.station_config(c),
                )
                for c in vehicles
            },
            fence=self.settings.geofence,
        )
        self.events: list[EventRecord] = []
        self.results: list[RequestResult] = []
        self.log: list[LogRecord] = []
        self._requests: dict[int, PendingRequest] = {}
        self._next_request = 1
        self._next_heartbeat = 0.0
        self._next_stats = 0.0
        self.ticks = 0
        self.shutting_down = False

    # ----------------------------------------------------------------- helpers
    def event(self, t: float, level: str, message: str, name: str = "station") -> None:
        self.events.append(EventRecord(t, level, message))
        payload = log_message(ns(t), message, _LEVELS.get(level, LogLevel.INFO), name)
        self.log.append(LogRecord(EVENTS_TOPIC, t, payload))

    def drain(self) -> tuple[list[EventRecord], list[RequestResult], list[LogRecord]]:
        out = (self.events, self.results, self.log)
        self.events, self.results, self.log = [], [], []
        return out

    # ----------------------------------------------------------------- inputs
    def on_link(self, t: float, name: str, state: str, detail: str, reconnects: int = 0) -> None:
        v = self.v[name]
        prev, v.link_state = v.link_state, state
        v.reconnects = reconnects
        if state == LOST:
            v.last_error = detail
            v.out.clear()
            if v.decoder is not None and hasattr(v.decoder, "reset"):
                v.decoder.reset()
            self.event(t, "error", f"{name}: link lost ({detail})", name)
            for p in list(v.pending.values()):
                self._resolve(t, v, p, False, f"{name}: link lost before {p.command.kind.name} ack")
            v.pending.clear()
        elif state == CONNECTED:
            v.last_error = ""
            again = " again" if prev == LOST else ""
            self.event(t, "info", f"{name}: link up{again} ({detail})", name)
            v.telemetry = None  # the vehicle's state is unknown until it reports
            v.armed = False
            v.latency.reset()

    def on_dropped(self, name: str, dropped: int) -> None:
        self.v[name].dropped = dropped

    def on_mocap(self, t: float, name: str, frame: MocapFrame) -> None:
        v = self.v.get(name)
        if v is None:
            return
        v.frame = frame
        v.last_frame = frame
        v.last_frame_rx = t
        p = frame.position
        self.log.append(
            LogRecord(v.topics.mocap_pose, t, pose_in_frame(ns(frame.t), p, 0.0, 0.0, frame.yaw))
        )

    # ----------------------------------------------------------------- the tick
    def service(self, t: float) -> None:
        """Between ticks: resend unacknowledged commands, give up after `command_tries`."""
        s = self.settings
        for v in self.v.values():
            for seq, p in list(v.pending.items()):
                if t - p.sent_t < s.command_retry_s:
                    continue
                if p.tries >= s.command_tries or not v.connected() or v.encoder is None:
                    del v.pending[seq]
                    self._resolve(
                        t,
                        v,
                        p,
                        False,
                        f"{v.name}: no acknowledgement of {p.command.kind.name} after "
                        f"{p.tries} tries (link {v.link_state})",
                    )
                    continue
                p.tries += 1
                p.sent_t = t
                v.out += v.encoder.encode(p.command)
                v.tx_frames.add(t)

    def tick(self, t: float) -> None:
        """One high-level step of every vehicle; set point frames queued for the ports."""
        s = self.settings
        self.ticks += 1
        frames = {}
        for n, v in self.v.items():
            frames[n] = v.frame
            v.frame = None
        if self.scenario is not None:
            for m in self.scenario.step(t):
                self.event(t, "warning" if "aborted" in m else "info", m)
        ticks = self.fleet.tick(t, frames)
        for n, tk in ticks.items():
            v = self.v[n]
            for e in tk.events:
                self.event(t, "info", e, n)
            for c in tk.commands:
                try:
                    self._command(t, v, c.kind, None, c.kind.name.lower())
                except ValidationError as e:
                    self.event(t, "warning", str(e), n)
            # a landing ended: a vehicle's own, or the coupled stack's (both go idle)
            landed = (
                v.prev_mode in (StationMode.LAND, StationMode.COUPLED)
                and tk.mode is StationMode.IDLE
            )
            if landed and s.disarm_on_landed and v.protocol == "v2" and v.connected() and v.armed:
                self._command(t, v, CommandKind.DISARM, None, "disarm")
                self.event(t, "info", f"{n}: landed, disarming", n)
            v.prev_mode = tk.mode
            age = v.mocap_age(t)
            stale = tk.mode is not StationMode.IDLE and (age is None or age > s.mocap_timeout_s)
            if stale != v.stale:
                v.stale = stale
                if stale:
                    self.event(
                        t,
                        "error",
                        f"{n}: motion capture lost in {tk.mode.value}: set points stopped, "
                        "the vehicle's failsafe takes over",
                        n,
                    )
                else:
                    self.event(t, "info", f"{n}: motion capture back, set points resumed", n)
            sent = False
            if v.connected() and not stale and v.encoder is not None:
                v.out += v.encoder.encode(tk.setpoint)
                v.latency.sent(t, tk.setpoint.seq)
                v.tx_frames.add(t)
                v.last_sent_tick = tk
                sent = True
                self.log.append(LogRecord(v.topics.setpoint, t, setpoint(tk.setpoint)))
            v.last_tick = tk
            st = self.station(n)
            self.log.append(
                LogRecord(
                    v.topics.station,
                    t,
                    station_payload(t, tk, st, sent, age),
                )
            )
            if tk.hl is not None:
                self.log.append(LogRecord(v.topics.hl_command, t, hl_command_from_output(tk.hl)))
        if t >= self._next_heartbeat:
            self._next_heartbeat = t + 1.0 / s.heartbeat_hz
            for v in self.v.values():
                if v.protocol == "v2" and v.connected():
                    v.hb_seq = (v.hb_seq + 1) & 0xFF
                    v.out += v2.encode(Heartbeat(uptime_s=t, seq=v.hb_seq))
                    v.tx_frames.add(t)
        if t >= self._next_stats:
            self._next_stats = t + 1.0 / s.link_stats_hz
            for v in self.v.values():
                self.log.append(LogRecord(v.topics.link, t, link_stats(t, v)))

    def take_output(self, t: float, name: str) -> bytes:
        """Bytes queued for `name`'s port (cleared); logged as sent."""
        v = self.v[name]
        if not v.out:
            return b""
        data = bytes(v.out)
        v.out.clear()
        v.tx_bytes.add(t, len(data))
        self.log.append(LogRecord(v.topics.serial_tx, t, raw_payload(t, data)))
        return data

    # ----------------------------------------------------------------- views
    def loop_record(
        self, t: float, p50: float | None, p99: float | None, extra: dict[str, Any]
    ) -> None:
        self.log.append(
            LogRecord(
                LOOP_TOPIC,
                t,
                {
                    "t": t,
                    "rate_hz": self.settings.rate_hz,
                    "ticks": self.ticks,
                    "period_error_p50_s": p50,
                    "period_error_p99_s": p99,
                    **extra,
                },
            )
        )

    def gains(self) -> dict[str, dict[str, tuple[float, float, float]]]:
        out = {}
        for n, st in self.fleet.stations.items():
            g = st.gains_in_force
            out[n] = {"kp": g.kp, "kd": g.kd}
        return out

    def snapshot(
        self, t: float, p50: float | None = None, p99: float | None = None, **extra: Any
    ) -> Snapshot:
        return Snapshot(
            t=t,
            vehicles=tuple(
                vehicle_view(t, v, self.station(v.name), self.settings.baud)
                for v in self.v.values()
            ),
            hl_rate_hz=self.settings.rate_hz,
            hl_period_error_p50_s=p50,
            hl_period_error_p99_s=p99,
            gains=self.gains(),
            scenario=None if self.scenario is None else self.scenario.scenario.name,
            scenario_status="" if self.scenario is None else self.scenario.status(t),
            scenarios=() if self.pair is None else tuple(LIVE_SCENARIOS),
            pair=None if self.pair is None else (self.pair.upper, self.pair.lower),
            **extra,
        )
