"""The runtime's decisions, pure: operator requests, link bytes and motion capture in; bytes to
send, events, answers, log records and UI snapshots out. Time is an argument everywhere.

    handle(t, request) ─► validation, mode changes, commands (acknowledged, retried)
    on_rx(t, vehicle, bytes) ─► telemetry, acks, heartbeats; latency from echoed seqs
    on_mocap(t, vehicle, frame), on_link(t, vehicle, state, detail)
    tick(t) ─► GroundStation.tick (every vehicle's high-level step) ─► set point frames
    take_output(t, vehicle) → bytes for the port;  drain() → events, results, log records

The shell (`groundstation.runtime`) owns the clock, the ports, the UDP socket, the log file and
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

from dataclasses import replace
from typing import Any

from groundstation.bus import (
    EventRecord,
    RequestResult,
    SetGains,
    SetTarget,
    Shutdown,
    Snapshot,
    StartScenario,
    UiRequest,
    VehicleAction,
)
from groundstation.config import StationSettings, VehicleConfig
from groundstation.control.pd import ControlError, PDGains
from groundstation.fleet import GroundStation
from groundstation.links import CONNECTED, LOST
from groundstation.mcaplog import (
    LOOP_TOPIC,
    OPERATOR_TOPIC,
    LogLevel,
    hl_command_from_output,
    pose_in_frame,
    setpoint,
)
from groundstation.mcaplog.payloads import log_message
from groundstation.mcaplog.topics import EVENTS_TOPIC
from groundstation.mocap import MocapFrame
from groundstation.protocol import v2
from groundstation.protocol.messages import (
    ACK_REASON_TEXT,
    AckReason,
    Command,
    CommandAck,
    CommandKind,
    Heartbeat,
    Telemetry,
    VehicleMode,
)
from groundstation.runtime_vehicle import (
    LogRecord,
    Pending,
    PendingRequest,
    VehicleLink,
    VehicleState,
    autopilot_payload,
    describe,
    link_stats,
    ns,
    raw_payload,
    station_payload,
    vehicle_view,
)
from groundstation.station import Mode, StationError, VehicleStation
from groundstation.validation import ValidationError, validate_target

ACTIONS = ("arm", "disarm", "hold", "land", "kill", "idle", "calibrate")
_LEVELS = {"info": LogLevel.INFO, "warning": LogLevel.WARNING, "error": LogLevel.ERROR}


class StationCore:
    """The ground station's runtime logic for a set of vehicles (see the module docstring)."""

    def __init__(
        self,
        vehicles: tuple[VehicleConfig, ...],
        links: tuple[VehicleLink, ...],
        settings: StationSettings | None = None,
    ) -> None:
        self.settings = settings or StationSettings()
        by_name = {lk.name: lk for lk in links}
        missing = [v.name for v in vehicles if v.name not in by_name]
        if missing:
            raise ValueError(f"no link given for {', '.join(missing)}")
        self.v: dict[str, VehicleState] = {
            c.name: VehicleState(c, by_name[c.name], self.settings) for c in vehicles
        }
        self.fleet = GroundStation(
            {c.name: VehicleStation(c.name, c.hl_params(), c.station_config()) for c in vehicles}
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
    def station(self, name: str) -> VehicleStation:
        return self.fleet.stations[name]

    def event(self, t: float, level: str, message: str, name: str = "station") -> None:
        self.events.append(EventRecord(t, level, message))
        payload = log_message(ns(t), message, _LEVELS.get(level, LogLevel.INFO), name)
        self.log.append(LogRecord(EVENTS_TOPIC, t, payload))

    def drain(self) -> tuple[list[EventRecord], list[RequestResult], list[LogRecord]]:
        out = (self.events, self.results, self.log)
        self.events, self.results, self.log = [], [], []
        return out

    def _answer(self, t: float, req: UiRequest, ok: bool, message: str) -> None:
        self.results.append(RequestResult(req, ok, message))
        self.log.append(
            LogRecord(
                OPERATOR_TOPIC,
                t,
                {
                    "t": t,
                    "kind": type(req).__name__,
                    "request": describe(req),
                    "phase": "result",
                    "ok": ok,
                    "message": message,
                },
            )
        )
        if not ok:
            self.event(t, "warning", f"refused: {message}")

    def _targets(self, vehicle: str) -> list[str]:
        if vehicle == "*":
            return list(self.v)
        if vehicle not in self.v:
            raise ValidationError(f"no vehicle {vehicle!r}; vehicles: {', '.join(self.v)}")
        return [vehicle]

    # ----------------------------------------------------------------- requests
    def handle(self, t: float, req: UiRequest) -> None:
        """Act on an operator request; its `RequestResult` is queued now or when acked."""
        self.log.append(
            LogRecord(
                OPERATOR_TOPIC,
                t,
                {"t": t, "kind": type(req).__name__, "request": describe(req), "phase": "request"},
            )
        )
        try:
            if isinstance(req, SetTarget):
                self._set_target(t, req)
            elif isinstance(req, VehicleAction):
                self._action(t, req)
            elif isinstance(req, SetGains):
                self._set_gains(t, req)
            elif isinstance(req, StartScenario):
                self._answer(
                    t,
                    req,
                    False,
                    f"scenario {req.name!r} is not available in the live runtime yet "
                    "(coupling runs in the lockstep simulator: firmware-emu sim)",
                )
            elif isinstance(req, Shutdown):
                self.shutdown(t)
                self._answer(t, req, True, "shutting down")
            else:
                self._answer(t, req, False, f"unknown request {type(req).__name__}")
        except (ValidationError, StationError, ControlError) as e:
            self._answer(t, req, False, str(e))

    def _set_target(self, t: float, req: SetTarget) -> None:
        (name,) = self._targets(req.vehicle) if req.vehicle != "*" else [""]
        if not name:
            raise ValidationError("a set point is for one vehicle, not '*'")
        pos, yaw = validate_target(req.position, req.yaw, self.settings.geofence)
        v = self.v[name]
        msg = f"{name}: set point ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f}) m refused: "
        if v.protocol == "v2":
            if v.telemetry is None:
                raise ValidationError(msg + "no telemetry from the vehicle yet")
            if not v.armed:
                raise ValidationError(msg + "not armed; arm it first (a set point flies it)")
        age = v.mocap_age(t)
        if age is None or age > self.settings.mocap_timeout_s:
            raise ValidationError(msg + "no motion capture of it (a set point needs its position)")
        self.fleet.goto(t, name, pos, yaw)
        self._answer(t, req, True, f"{name} flying to ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f}) m")

    def _set_gains(self, t: float, req: SetGains) -> None:
        names = self._targets(req.vehicle)
        gains = PDGains(kp=req.kp, kd=req.kd)  # ControlError names a bad gain
        for n in names:
            st = self.station(n)
            st.hl_params = replace(st.hl_params, gains=gains)
            st.controller.params = st.hl_params
        self.event(t, "info", f"gains of {', '.join(names)}: kp {gains.kp}, kd {gains.kd}")
        self._answer(t, req, True, f"gains set for {', '.join(names)}")

    def _action(self, t: float, req: VehicleAction) -> None:
        if req.action not in ACTIONS:
            raise ValidationError(f"unknown action {req.action!r}; one of {', '.join(ACTIONS)}")
        names = self._targets(req.vehicle)
        rid = self._next_request
        self._next_request += 1
        pend = PendingRequest(req, set())
        self._requests[rid] = pend
        for n in names:
            try:
                note = self._action_one(t, n, req.action, rid)
            except (ValidationError, StationError) as e:
                pend.failures.append(str(e))
            else:
                if note:
                    pend.notes.append(note)
        self._maybe_finish(t, rid)

    def _action_one(self, t: float, name: str, action: str, rid: int) -> str | None:
        """Do `action` on one vehicle; a note if done now, None if waiting for an ack."""
        v, st = self.v[name], self.station(name)
        h = v.height()
        flying = h is not None and h > self.settings.airborne_m and st.mode is not Mode.IDLE
        if action == "kill":
            st.idle()
            self.event(t, "error", f"KILL {name}", name)
            return self._command(t, v, CommandKind.KILL, rid, "KILL")
        if action == "land":
            self.fleet.land(name)
            return f"{name} landing"
        if action == "hold":
            age = v.mocap_age(t)
            if age is None or age > self.settings.mocap_timeout_s:
                raise ValidationError(f"{name}: hold needs motion capture of it")
            st.hold()
            return f"{name} holding"
        if action in ("idle", "disarm") and flying:
            raise ValidationError(
                f"{name} is flying (z = {h:.2f} m): {action} would drop it; land first, or kill"
            )
        if action == "idle":
            st.idle()
            return f"{name} idle"
        if action == "disarm":
            st.idle()
            return self._command(t, v, CommandKind.DISARM, rid, "disarm")
        # arm, calibrate: from idle only
        if st.mode is not Mode.IDLE:
            raise ValidationError(f"{name} is in {st.mode.value}: {action} from idle only")
        kind = CommandKind.ARM if action == "arm" else CommandKind.CALIBRATE
        return self._command(t, v, kind, rid, action)

    def _command(
        self, t: float, v: VehicleState, kind: CommandKind, rid: int | None, what: str
    ) -> str | None:
        if v.protocol != "v2" or v.encoder is None:
            if kind is CommandKind.KILL:
                return (
                    f"{v.name}: v1 carries no commands; set points now at idle thrust "
                    "(the vehicle's own switch or failsafe stops the motors)"
                )
            raise ValidationError(f"{v.name}: v1 carries no commands; {what} needs protocol v2")
        if not v.connected():
            extra = (
                "; its failsafe stops the motors 2 s after the last set point"
                if kind is CommandKind.KILL
                else ""
            )
            raise ValidationError(f"{v.name}: link {v.link_state}, {what} not sent{extra}")
        v.cmd_seq = (v.cmd_seq + 1) & 0xFF
        cmd = Command(kind, v.cmd_seq)
        v.out += v.encoder.encode(cmd)
        v.tx_frames.add(t)
        v.pending[cmd.seq] = Pending(cmd, t, 1, rid)
        if rid is not None:
            self._requests[rid].parts.add(v.name)
        return None

    def _maybe_finish(self, t: float, rid: int) -> None:
        pend = self._requests.get(rid)
        if pend is None or pend.parts:
            return
        del self._requests[rid]
        ok = not pend.failures
        self._answer(t, pend.request, ok, "; ".join(pend.failures + pend.notes))

    def _resolve(self, t: float, v: VehicleState, p: Pending, ok: bool, msg: str) -> None:
        if p.request_id is None:
            if not ok:
                self.event(t, "warning", msg, v.name)
            return
        pend = self._requests.get(p.request_id)
        if pend is None:
            return
        pend.parts.discard(v.name)
        (pend.notes if ok else pend.failures).append(msg)
        self._maybe_finish(t, p.request_id)

    def shutdown(self, t: float) -> None:
        """Quitting: every station idle, every armed vehicle disarmed (v2)."""
        self.shutting_down = True
        for v in self.v.values():
            self.station(v.name).idle()
            if v.protocol == "v2" and v.connected() and v.armed:
                self._command(t, v, CommandKind.DISARM, None, "disarm")
        self.event(t, "info", "shutdown: stations idle, armed vehicles disarmed")

    def commands_pending(self) -> bool:
        return any(v.pending for v in self.v.values())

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

    def on_rx(self, t: float, name: str, data: bytes) -> None:
        v = self.v[name]
        if not data:
            return
        v.rx_bytes.add(t, len(data))
        v.rx_last_t = t
        self.log.append(LogRecord(v.topics.serial_rx, t, raw_payload(t, data)))
        if v.decoder is None:
            return
        for msg in v.decoder.feed(data):
            v.rx_frames.add(t)
            if isinstance(msg, Telemetry):
                self._telemetry(t, v, msg)
            elif isinstance(msg, CommandAck):
                self._ack(t, v, msg)
            elif isinstance(msg, Heartbeat):
                v.heartbeat_t = t

    def _telemetry(self, t: float, v: VehicleState, m: Telemetry) -> None:
        prev = v.telemetry
        if prev is not None and m.t < prev.t - 0.5:
            self.event(
                t,
                "warning",
                f"{v.name}: vehicle restarted (its clock went from {prev.t:.1f} s to {m.t:.1f} s)",
                v.name,
            )
            v.latency.reset()
            prev = None
        v.telemetry, v.telemetry_t = m, t
        v.armed = m.armed  # the downlink is in order: this frame left after any earlier ack
        v.latency.telemetry(t, m.t, m.last_seq, m.last_seq_t)
        self.log.append(
            LogRecord(
                v.topics.autopilot,
                t,
                autopilot_payload(t, m),
            )
        )
        st = self.station(v.name)
        if prev is None:
            self.event(
                t,
                "warning" if m.failsafe.value else "info",
                f"{v.name}: telemetry: {m.mode.name.lower()}, armed {m.armed}, "
                f"failsafe {m.failsafe.name}"
                + (f", calibration {m.calibration_remaining_s:.1f} s left" if m.led_on else ""),
                v.name,
            )
        else:
            if prev.failsafe is not m.failsafe:
                lvl = "info" if m.failsafe.value == 0 else "error"
                self.event(t, lvl, f"{v.name}: failsafe {m.failsafe.name}", v.name)
            if prev.mode is VehicleMode.CALIBRATING and m.mode is not VehicleMode.CALIBRATING:
                self.event(t, "info", f"{v.name}: calibrated, ready to arm", v.name)
            if prev.armed != m.armed:
                self.event(t, "info", f"{v.name}: {'armed' if m.armed else 'disarmed'}", v.name)
        if not m.armed and st.mode is not Mode.IDLE and not self._arm_pending(v):
            st.idle()
            self.event(
                t,
                "warning",
                f"{v.name}: vehicle not armed (failsafe {m.failsafe.name}): station idle; "
                "re-arm to fly",
                v.name,
            )

    def _arm_pending(self, v: VehicleState) -> bool:
        return any(p.command.kind is CommandKind.ARM for p in v.pending.values())

    def _ack(self, t: float, v: VehicleState, ack: CommandAck) -> None:
        p = v.pending.get(ack.seq & 0xFF)
        if p is None or p.command.kind is not ack.kind:
            return
        del v.pending[ack.seq & 0xFF]
        kind = ack.kind.name.lower()
        if ack.accepted:
            if ack.kind is CommandKind.ARM:
                v.armed = True  # before the next telemetry says so
            elif ack.kind in (CommandKind.DISARM, CommandKind.KILL):
                v.armed = False
            extra = f" ({ack.reason})" if ack.reason else ""
            self._resolve(t, v, p, True, f"{v.name}: {kind} accepted{extra}")
            return
        reason = ack.reason or ACK_REASON_TEXT.get(ack.reason_code or AckReason.OTHER, "")
        tl = v.telemetry
        if ack.reason_code is AckReason.CALIBRATING and tl is not None and tl.led_on:
            reason += f" ({tl.calibration_remaining_s:.1f} s left)"
        self._resolve(t, v, p, False, f"{v.name}: {kind} refused by the vehicle: {reason}")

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
            landed = v.prev_mode is Mode.LAND and tk.mode is Mode.IDLE
            if landed and s.disarm_on_landed and v.protocol == "v2" and v.connected() and v.armed:
                self._command(t, v, CommandKind.DISARM, None, "disarm")
                self.event(t, "info", f"{n}: landed, disarming", n)
            v.prev_mode = tk.mode
            age = v.mocap_age(t)
            stale = tk.mode is not Mode.IDLE and (age is None or age > s.mocap_timeout_s)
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
            g = st.hl_params.gains if st.scheduler is None else st.scheduler.gains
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
            **extra,
        )


__all__ = ["ACTIONS", "LogRecord", "StationCore", "VehicleLink", "describe", "ns"]
