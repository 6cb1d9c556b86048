"""The runtime's decisions, pure: operator requests, link bytes and motion capture in; bytes to
send, events, answers, log records and UI snapshots out. Time is an argument everywhere.

    handle(t, request) ─► validation, mode changes, commands (acknowledged, retried)
    on_rx(t, vehicle, bytes) ─► telemetry, acks, heartbeats; latency (`runtime.downlink`)
    on_mocap(t, vehicle, frame), on_link(t, vehicle, state, detail)
    tick(t) ─► Fleet.tick (every vehicle's high-level step) ─► set point frames
    take_output(t, vehicle) → bytes for the port;  drain() → events, results, log records

`StationCore` owns the vehicles' state (`VehicleState` by name), the fleet (every vehicle's
`VehicleStation`), the journal (events, answers, log records until drained) and the tick's
schedule (heartbeats, link statistics); it is built from two pieces it owns and hands those
shared parts to: `requests` (`OperatorRequests`: validation, commands, acknowledged requests,
the live scenario) and `downlink` (`Downlink`: what the vehicles send).

The shell (`groundstation.runtime.shell`) owns the clock, the ports, the UDP socket, the log file
and the pipe to the UI; it calls these methods and moves bytes. Safety policy lives here:

- a set point is refused (nothing sent) if it is not finite, outside the geofence or below
  the ground, if the vehicle is not armed (v2), or without motion capture of it;
- arm/calibrate only from the station's idle mode (idle pulse); idle and disarm are refused
  while the vehicle flies (use land, or kill); kill is never refused and goes out at once;
- when the vehicle reports itself disarmed (failsafe, reboot, kill) the station goes idle;
- motion capture of a flying vehicle that stops: hold, then land (`station.dropout`): after
  0.1 s a goto or intercept holds; older than `mocap_timeout_s` the station lands and the set
  points stop: the vehicle's own link-loss failsafe (level and descend, then motors off)
  takes over until it is seen again.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from groundstation.bus import EventRecord, RequestResult, Snapshot, UiRequest
from groundstation.mcaplog.payloads import (
    hl_command_from_output,
    log_time_ns,
    pose_in_frame,
    setpoint,
)
from groundstation.mcaplog.topics import LOOP_TOPIC
from groundstation.mocap.frame import MocapFrame
from groundstation.protocol import v2
from groundstation.protocol.messages import CommandKind, Heartbeat
from groundstation.runtime.downlink import Downlink
from groundstation.runtime.journal import Journal
from groundstation.runtime.links import CONNECTED, LOST
from groundstation.runtime.requests import OperatorRequests
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.vehicle import (
    LogRecord,
    VehiclePort,
    VehicleState,
    link_stats,
    raw_payload,
    station_payload,
    vehicle_view,
)
from groundstation.scenarios.catalogue import LIVE_SCENARIOS
from groundstation.scenarios.pair import PairConfig
from groundstation.scenarios.runner import ScenarioRun
from groundstation.station.config import VehicleConfig
from groundstation.station.dropout import DropoutAction, DropoutPolicy
from groundstation.station.errors import ValidationError
from groundstation.station.fleet import Fleet
from groundstation.station.types import StationMode
from groundstation.station.vehicle import VehicleStation


class StationCore:
    """The ground station's runtime logic for a set of vehicles (see the module docstring).

    Owns `v` (the vehicles' state by name), `fleet`, `journal`, `requests` and `downlink`, the
    tick count and the heartbeat and link-statistics schedule; `settings` and `pair` are the
    configuration it was given.
    """

    def __init__(
        self,
        vehicles: tuple[VehicleConfig, ...],
        links: tuple[VehiclePort, ...],
        settings: RuntimeSettings | None = None,
        pair: PairConfig | None = None,
        auth: Mapping[str, Any] | None = None,
    ) -> None:
        """``auth``: per vehicle whose uplink is sealed, its `AuthEncoder` (made by the shell
        from the key file and the wall clock: `groundstation.keys.provision.radio_encoder`)."""
        self.settings = settings or RuntimeSettings()
        self.pair = pair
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
            c.name: VehicleState(c, by_name[c.name], self.settings, (auth or {}).get(c.name))
            for c in vehicles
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
        self.journal = Journal()
        self.requests = OperatorRequests(self.v, self.fleet, self.settings, self.journal, pair)
        self.downlink = Downlink(self.v, self.fleet, self.journal, self.requests.resolve)
        self.dropout = DropoutPolicy(land_after_s=self.settings.mocap_timeout_s)
        self._next_heartbeat = 0.0
        self._next_stats = 0.0
        self.ticks = 0

    # ----------------------------------------------------------------- helpers
    def event(self, t: float, level: str, message: str, name: str = "station") -> None:
        """An event for the operator (and the log) at `t`."""
        self.journal.event(t, level, message, name)

    def drain(self) -> tuple[list[EventRecord], list[RequestResult], list[LogRecord]]:
        """Events, answers and log records since the last drain."""
        return self.journal.drain()

    def station(self, name: str) -> VehicleStation:
        """`name`'s high-level station (mode, set point, controller)."""
        return self.fleet.stations[name]

    @property
    def scenario(self) -> ScenarioRun | None:
        """The live scenario run the operator started, if any (owned by `requests`)."""
        return self.requests.scenario

    @property
    def shutting_down(self) -> bool:
        """Whether a shutdown was asked for (owned by `requests`)."""
        return self.requests.shutting_down

    # ----------------------------------------------------------------- requests
    def handle(self, t: float, req: UiRequest) -> None:
        """Act on an operator request; its `RequestResult` is queued now or when acked."""
        self.requests.handle(t, req)

    def shutdown(self, t: float) -> None:
        """Quitting: every station idle, every armed vehicle disarmed (v2)."""
        self.requests.shutdown(t)

    def commands_pending(self) -> bool:
        """Whether any vehicle has a command not yet acknowledged or given up."""
        return self.requests.commands_pending()

    # ----------------------------------------------------------------- inputs
    def on_rx(self, t: float, name: str, data: bytes) -> None:
        """Bytes from `name`'s port at `t` (see `Downlink.on_rx`)."""
        self.downlink.on_rx(t, name, data)

    def on_link(self, t: float, name: str, state: str, detail: str, reconnects: int = 0) -> None:
        """`name`'s port changed state at `t` (`Link`'s connected/lost, with why)."""
        v = self.v[name]
        prev, v.link_state = v.link_state, state
        v.reconnects = reconnects
        v.watch.reset()
        if state == LOST:
            v.last_error = detail
            v.out.clear()
            if v.decoder is not None and hasattr(v.decoder, "reset"):
                v.decoder.reset()
            self.journal.event(t, "error", f"{name}: link lost ({detail})", name)
            for p in list(v.pending.values()):
                self.requests.resolve(
                    t, v, p, False, f"{name}: link lost before {p.command.kind.name} ack"
                )
            v.pending.clear()
        elif state == CONNECTED:
            v.last_error = ""
            again = " again" if prev == LOST else ""
            self.journal.event(t, "info", f"{name}: link up{again} ({detail})", name)
            v.telemetry = None  # the vehicle's state is unknown until it reports
            v.armed = False
            v.latency.reset()

    def on_dropped(self, name: str, dropped: int) -> None:
        """The count of bytes `name`'s port has dropped so far (shown and logged)."""
        self.v[name].dropped = dropped

    def on_mocap(self, t: float, name: str, frame: MocapFrame) -> None:
        """A motion capture frame of `name` that arrived at `t` (unknown names are ignored)."""
        v = self.v.get(name)
        if v is None:
            return
        v.frame = frame
        v.last_frame = frame
        v.last_frame_rx = t
        v.mocap_frames.add(t)
        p = frame.position
        self.journal.record(
            v.topics.mocap_pose, t, pose_in_frame(log_time_ns(frame.t), p, 0.0, 0.0, frame.yaw)
        )

    # ----------------------------------------------------------------- the tick
    def service(self, t: float) -> None:
        """Between ticks: resend unacknowledged commands, give up after `command_tries`."""
        s = self.settings
        for v in self.v.values():
            quiet = v.watch.check(t) if v.connected() else None
            if quiet is not None:
                v.last_error = f"no telemetry for {quiet.quiet_s:.2f} s (port open)"
                self.journal.event(t, "error", f"{v.name}: link lost ({v.last_error})", v.name)
            for seq, p in list(v.pending.items()):
                if t - p.sent_t < s.command_retry_s:
                    continue
                if p.tries >= s.command_tries or not v.connected() or v.encoder is None:
                    del v.pending[seq]
                    self.requests.resolve(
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
        run = self.requests.scenario
        if run is not None:
            for m in run.step(t):
                self.journal.event(t, "warning" if "aborted" in m else "info", m)
        ticks = self.fleet.tick(t, frames)
        for n, tk in ticks.items():
            v = self.v[n]
            for e in tk.events:
                self.journal.event(t, "info", e, n)
            for c in tk.commands:
                try:
                    self.requests.command(t, v, c.kind, None, c.kind.name.lower())
                except ValidationError as e:
                    self.journal.event(t, "warning", str(e), n)
            # a landing ended: a vehicle's own, or the coupled stack's (both go idle)
            landed = (
                v.prev_mode in (StationMode.LAND, StationMode.COUPLED)
                and tk.mode is StationMode.IDLE
            )
            if landed and s.disarm_on_landed and v.protocol == "v2" and v.connected() and v.armed:
                self.requests.command(t, v, CommandKind.DISARM, None, "disarm")
                self.journal.event(t, "info", f"{n}: landed, disarming", n)
            v.prev_mode = tk.mode
            age = v.mocap_age(t)
            drop = self.dropout.step(n, tk.mode, age)  # hold, then land (station/dropout)
            if drop.action is DropoutAction.HOLD:
                self.station(n).hold()
                self.journal.event(
                    t, "warning", f"{n}: motion capture lost for {age:.2f} s: holding", n
                )
            elif drop.action is DropoutAction.LAND:
                self.fleet.land(n)
            stale = drop.stale
            if stale != v.stale:
                v.stale = stale
                if stale:
                    self.journal.event(
                        t,
                        "error",
                        f"{n}: motion capture lost in {tk.mode.value}: landing; set points "
                        "stopped, the vehicle's failsafe takes over until it is seen again",
                        n,
                    )
                else:
                    self.journal.event(
                        t, "info", f"{n}: motion capture back, set points resumed", n
                    )
            sent = False
            if v.connected() and not stale and v.encoder is not None:
                v.out += v.encoder.encode(tk.setpoint)
                v.latency.sent(t, tk.setpoint.seq)
                v.tx_frames.add(t)
                v.last_sent_tick = tk
                sent = True
                self.journal.record(v.topics.setpoint, t, setpoint(tk.setpoint))
            v.last_tick = tk
            st = self.station(n)
            self.journal.record(v.topics.station, t, station_payload(t, tk, st, sent, age))
            if tk.hl is not None:
                self.journal.record(v.topics.hl_command, t, hl_command_from_output(tk.hl))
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
                self.journal.record(v.topics.link, t, link_stats(t, v))

    def take_output(self, t: float, name: str) -> bytes:
        """Bytes queued for `name`'s port (cleared); logged as sent."""
        v = self.v[name]
        if not v.out:
            return b""
        data = bytes(v.out)
        v.out.clear()
        v.tx_bytes.add(t, len(data))
        self.journal.record(v.topics.serial_tx, t, raw_payload(t, data))
        return data

    # ----------------------------------------------------------------- views
    def loop_record(
        self, t: float, p50: float | None, p99: float | None, extra: dict[str, Any]
    ) -> None:
        """The loop's own record (/loop): rate, ticks, period error percentiles and `extra`."""
        self.journal.record(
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

    def gains(self) -> dict[str, dict[str, tuple[float, float, float]]]:
        """The PD gains in force per vehicle."""
        out = {}
        for n, st in self.fleet.stations.items():
            g = st.gains_in_force
            out[n] = {"kp": g.kp, "kd": g.kd}
        return out

    def snapshot(
        self, t: float, p50: float | None = None, p99: float | None = None, **extra: Any
    ) -> Snapshot:
        """What the UI shows at `t`: every vehicle, the loop's rate and period error, gains, the
        live scenario; `extra` fields as given."""
        run = self.requests.scenario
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
            scenario=None if run is None else run.scenario.name,
            scenario_status="" if run is None else run.status(t),
            scenarios=() if self.pair is None else tuple(LIVE_SCENARIOS),
            pair=None if self.pair is None else (self.pair.upper, self.pair.lower),
            **extra,
        )
