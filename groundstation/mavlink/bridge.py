"""The MAVLink bridge's decisions, pure: decoded MAVLink messages and the runtime's state in;
the runtime's own requests and MAVLink messages to send out. Time is an argument everywhere.

    on_message(t, msg) ─► UiRequests (VehicleAction, SetTarget) for `StationCore.handle`,
                          or a COMMAND_ACK at once (unsupported, malformed, the kill latch)
    on_snapshot(t, snap)  the newest state: what HEARTBEAT … LOCAL_POSITION_NED report
    on_result(t, result)  the runtime's answer to one of our requests ─► COMMAND_ACK (+ the
                          refusal's reason as STATUSTEXT); False if it was not ours
    on_event(t, event)    a runtime event ─► STATUSTEXT from the vehicle it names
    on_operator(t, req)   what the operator (the UI) asked: a KILL latches (below)
    poll(t)               every (system id, message) due now: HEARTBEAT 1 Hz, SYS_STATUS 1 Hz,
                          ATTITUDE and LOCAL_POSITION_NED at `stream_hz`, answers, texts

Each vehicle is one MAVLink system (system ids 1, 2, … in vehicle order; component
MAV_COMP_ID_AUTOPILOT1). Safety: every request goes through the runtime's own validation
(geofence, altitude, calibration, armed state) exactly as the operator's do, so a MAVLink client
can never arm or fly a vehicle that the runtime would refuse; after the operator's KILL of a
vehicle, arming it over MAVLink is refused until the operator arms it again from the station,
so the operator's KILL always wins. A forced disarm (param2 = 21196) is a KILL: a client may
always stop a vehicle.

HEARTBEAT: MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_GENERIC; base_mode has CUSTOM_MODE_ENABLED,
SAFETY_ARMED while armed and GUIDED_ENABLED while the station flies it; custom_mode is the
station mode (`CUSTOM_MODES`); system_status is UNINIT before telemetry, CALIBRATING during the
IMU calibration, CRITICAL on the link-loss failsafe's level-and-descend stage or a lost link,
EMERGENCY once it has cut the motors, ACTIVE armed, STANDBY disarmed. ATTITUDE is the attitude
the vehicle reports (its IMU frame is MAVLink's FRD convention; rates are not reported: 0);
LOCAL_POSITION_NED is the station's view (newest motion capture, α-β velocity) in NED
(`groundstation.mavlink.frames`). SYS_STATUS's drop_rate_comm is the share of frames from the
vehicle that the station's decoder rejected over the last report period.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import common as mav

from groundstation.bus import (
    EventRecord,
    RequestResult,
    SetTarget,
    Snapshot,
    UiRequest,
    VehicleAction,
    VehicleView,
)
from groundstation.mavlink.frames import (
    frd_offset_to_ned,
    ned_to_world,
    world_to_ned,
    yaw_ned_to_world,
    yaw_world_to_ned,
)

COMPONENT_ID = mav.MAV_COMP_ID_AUTOPILOT1
CUSTOM_MODES = ("idle", "hold", "goto", "land", "intercept", "coupled")  # custom_mode = index
FORCE_DISARM = 21196.0  # MAV_CMD_COMPONENT_ARM_DISARM param2: disarm even in flight
STATUSTEXT_LEN = 50
SEVERITY = {"info": mav.MAV_SEVERITY_INFO, "warning": mav.MAV_SEVERITY_WARNING,
            "error": mav.MAV_SEVERITY_ERROR}  # fmt: skip
# SET_POSITION_TARGET_LOCAL_NED type_mask bits
IGNORE_POSITION = 0b111
IGNORE_YAW = 1 << 10
ABSOLUTE_FRAMES = (mav.MAV_FRAME_LOCAL_NED,)
OFFSET_FRAMES = (mav.MAV_FRAME_LOCAL_OFFSET_NED,)
BODY_FRAMES = (mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED, mav.MAV_FRAME_BODY_FRD)

Outgoing = tuple[int, Any]  # (system id, a pymavlink message object)


@dataclass(frozen=True)
class BridgeSettings:
    """The bridge's rates [Hz]."""

    heartbeat_hz: float = 1.0
    stream_hz: float = 10.0  # ATTITUDE, LOCAL_POSITION_NED
    status_hz: float = 1.0  # SYS_STATUS
    gcs_timeout_s: float = 3.0  # a client silent this long counts as gone (an event)


@dataclass
class _Asked:
    """A request of ours waiting for the runtime's answer."""

    request: UiRequest
    sysid: int
    command: int | None  # MAV_CMD_… for a COMMAND_LONG; None for a position target
    client: tuple[int, int]  # (system, component) of the client that asked


@dataclass
class _LinkCount:
    t: float | None = None
    bad: int = 0
    rate: int = 0  # drop_rate_comm [c%]


@dataclass
class _Stream:
    next_heartbeat: float = 0.0
    next_stream: float = 0.0
    next_status: float = 0.0
    counts: dict[str, _LinkCount] = field(default_factory=dict)


def _ascii(text: str) -> str:
    return text.replace("…", "..").replace("→", "->").encode("ascii", "replace").decode()


def statustext(severity: int, text: str, text_id: int) -> list[Any]:
    """STATUSTEXT messages for `text`: one, or MAVLink 2 chunks of 50 characters with `text_id`
    (a non-zero id shared by the chunks, `chunk_seq` counting them) when it is longer."""
    raw = _ascii(text).encode()
    if len(raw) <= STATUSTEXT_LEN:
        return [mav.MAVLink_statustext_message(severity, raw, 0, 0)]
    chunks = [raw[i : i + STATUSTEXT_LEN] for i in range(0, len(raw), STATUSTEXT_LEN)]
    return [mav.MAVLink_statustext_message(severity, c, text_id, k) for k, c in enumerate(chunks)]


def result_code(result: RequestResult) -> int:
    """The MAV_RESULT for the runtime's answer: ACCEPTED; TEMPORARILY_REJECTED while the vehicle
    calibrates; FAILED when the vehicle refused or never answered; DENIED when the runtime's own
    validation refused it (geofence, altitude, mode, armed state)."""
    if result.ok:
        return int(mav.MAV_RESULT_ACCEPTED)
    m = result.message.lower()
    if "calibrat" in m:
        return int(mav.MAV_RESULT_TEMPORARILY_REJECTED)
    if "refused by the vehicle" in m or "no acknowledgement" in m or "link lost" in m:
        return int(mav.MAV_RESULT_FAILED)
    return int(mav.MAV_RESULT_DENIED)


class MavlinkBridge:
    """The bridge for a set of vehicles (see the module docstring).

    Owns the system-id map, the newest snapshot, the requests it asked waiting for answers,
    the kill latch (vehicles the operator killed), the streams' schedule, the messages queued
    to send and the notes for the operator (`take_notes`).
    """

    def __init__(self, vehicles: Sequence[str], settings: BridgeSettings | None = None) -> None:
        self.settings = settings or BridgeSettings()
        self.sysids: dict[str, int] = {n: i + 1 for i, n in enumerate(vehicles)}
        self.names: dict[int, str] = {i: n for n, i in self.sysids.items()}
        self.snapshot: Snapshot | None = None
        self.killed: set[str] = set()
        self.clients: dict[tuple[int, int], float] = {}  # GCS (sys, comp) → last heard [s]
        self._asked: list[_Asked] = []
        self._out: list[Outgoing] = []
        self._notes: list[str] = []
        self._stream = _Stream()
        self._text_id = 0
        self._name_re = re.compile(
            r"\b("
            + "|".join(re.escape(n) for n in sorted(vehicles, key=len, reverse=True))
            + r")\b"
        )

    # ----------------------------------------------------------------- inputs
    def view(self, name: str) -> VehicleView | None:
        if self.snapshot is None:
            return None
        return next((v for v in self.snapshot.vehicles if v.name == name), None)

    def on_snapshot(self, t: float, snap: Snapshot) -> None:
        """The runtime's newest state."""
        self.snapshot = snap

    def on_operator(self, t: float, req: UiRequest) -> None:
        """A request from the operator's UI (not ours): a KILL latches the vehicles it kills
        against MAVLink arming; the operator's own arm releases the latch."""
        if not isinstance(req, VehicleAction):
            return
        names = list(self.sysids) if req.vehicle == "*" else [req.vehicle]
        if req.action == "kill":
            self.killed.update(n for n in names if n in self.sysids)
        elif req.action == "arm":
            self.killed.difference_update(names)

    def on_message(self, t: float, msg: Any) -> list[UiRequest]:
        """A decoded MAVLink message from a client; the requests to hand to the runtime
        (`StationCore.handle`), in order. Answers that need no runtime are queued at once."""
        kind = msg.get_type()
        src = (int(msg.get_srcSystem()), int(msg.get_srcComponent()))
        if kind == "HEARTBEAT":
            if src not in self.clients or t - self.clients[src] > self.settings.gcs_timeout_s:
                self._notes.append(f"mavlink: client {src[0]}:{src[1]} connected")
            self.clients[src] = t
            return []
        if kind == "COMMAND_LONG":
            return self._command_long(t, msg, src)
        if kind == "SET_POSITION_TARGET_LOCAL_NED":
            return self._position_target(t, msg, src)
        return []

    def _command_long(self, t: float, msg: Any, src: tuple[int, int]) -> list[UiRequest]:
        cmd = int(msg.command)
        name = self.names.get(int(msg.target_system))
        if name is None:  # another system's (or a broadcast): not ours to answer
            return []
        sysid = self.sysids[name]
        if cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            arm = msg.param1 >= 0.5
            if arm:
                action = "arm"
            elif math.isclose(msg.param2, FORCE_DISARM):
                action = "kill"
            else:
                action = "disarm"
        elif cmd == mav.MAV_CMD_NAV_LAND:
            action = "land"
        else:
            self._ack(sysid, cmd, mav.MAV_RESULT_UNSUPPORTED, src)
            return []
        if any(a.sysid == sysid and a.command == cmd for a in self._asked):
            self._ack(sysid, cmd, mav.MAV_RESULT_IN_PROGRESS, src)  # a client's retry
            return []
        if action == "arm" and name in self.killed:
            reason = f"{name} was killed by the operator: arm it from the station first"
            self._ack(sysid, cmd, mav.MAV_RESULT_DENIED, src)
            self._text(sysid, mav.MAV_SEVERITY_WARNING, f"refused: {reason}")
            self._notes.append(f"mavlink: {action} {name} refused: {reason}")
            return []
        req = VehicleAction(name, action)
        self._asked.append(_Asked(req, sysid, cmd, src))
        self._notes.append(f"mavlink: {action} {name} from client {src[0]}:{src[1]}")
        return [req]

    def _position_target(self, t: float, msg: Any, src: tuple[int, int]) -> list[UiRequest]:
        name = self.names.get(int(msg.target_system))
        if name is None:
            return []
        sysid = self.sysids[name]
        frame, mask = int(msg.coordinate_frame), int(msg.type_mask)
        try:
            if mask & IGNORE_POSITION == IGNORE_POSITION:
                raise ValueError("only position targets are flown (type_mask ignores position)")
            target = self._target_world(name, frame, (msg.x, msg.y, msg.z))
        except ValueError as e:
            self._text(sysid, mav.MAV_SEVERITY_WARNING, f"refused: {name}: {e}")
            self._notes.append(f"mavlink: position target for {name} refused: {e}")
            return []
        v = self.view(name)
        if mask & IGNORE_YAW:
            yaw = 0.0 if v is None else v.yaw_sp
        else:
            yaw = yaw_ned_to_world(float(msg.yaw))
        req = SetTarget(name, target, yaw)
        self._asked.append(_Asked(req, sysid, None, src))
        self._notes.append(
            f"mavlink: {name} position target ({target[0]:.2f}, {target[1]:.2f}, "
            f"{target[2]:.2f}) m from client {src[0]}:{src[1]}"
        )
        return [req]

    def _target_world(
        self, name: str, frame: int, xyz: tuple[float, float, float]
    ) -> tuple[float, float, float]:
        """The target in quadlink's frame; ValueError saying why not."""
        if frame in ABSOLUTE_FRAMES:
            return ned_to_world(xyz)
        if frame not in OFFSET_FRAMES + BODY_FRAMES:
            raise ValueError(
                f"coordinate frame {frame} not supported (use MAV_FRAME_LOCAL_NED, "
                "LOCAL_OFFSET_NED or BODY_FRD)"
            )
        v = self.view(name)
        if v is None or v.position is None:
            raise ValueError("a relative target needs motion capture of the vehicle")
        here = world_to_ned(v.position)
        if frame in BODY_FRAMES:
            heading = yaw_world_to_ned(v.yaw or 0.0)
            off = frd_offset_to_ned(xyz, heading)
        else:
            off = (float(xyz[0]), float(xyz[1]), float(xyz[2]))
        return ned_to_world(tuple(h + o for h, o in zip(here, off, strict=True)))

    def owns(self, result: RequestResult) -> bool:
        """Whether `result` answers one of our requests (by identity: the UI's are others)."""
        return any(a.request is result.request for a in self._asked)

    def on_result(self, t: float, result: RequestResult) -> bool:
        """The runtime's answer to a request; True (and answered over MAVLink) if it was ours."""
        asked = next((a for a in self._asked if a.request is result.request), None)
        if asked is None:
            return False
        self._asked.remove(asked)
        code = result_code(result)
        if asked.command is not None:
            self._ack(asked.sysid, asked.command, code, asked.client)
        if not result.ok:
            name = self.names[asked.sysid]
            why = result.message if name in result.message else f"{name}: {result.message}"
            self._text(asked.sysid, mav.MAV_SEVERITY_WARNING, f"refused: {why}")
        elif asked.command is None:
            self._text(asked.sysid, mav.MAV_SEVERITY_INFO, result.message)
        return True

    def on_event(self, t: float, ev: EventRecord) -> None:
        """A runtime event → STATUSTEXT from the vehicle it names (the first one), else from
        system 1. Refusals are left out (a client hears the refusals of its own requests), and so
        are the bridge's own notes."""
        if ev.message.startswith(("refused: ", "mavlink: ")):  # its own notes stay home
            return
        m = self._name_re.search(ev.message)
        sysid = self.sysids[m.group(1)] if m else 1
        self._text(sysid, SEVERITY.get(ev.level, mav.MAV_SEVERITY_INFO), ev.message)

    # ----------------------------------------------------------------- outputs
    def take_notes(self) -> list[str]:
        """What the bridge did, for the operator's event log (cleared)."""
        notes, self._notes = self._notes, []
        return notes

    def poll(self, t: float) -> list[Outgoing]:
        """Every message due at `t` (cleared): answers and texts queued since the last call,
        then the periodic streams."""
        out, self._out = self._out, []
        s, st = self.settings, self._stream
        for c, last in list(self.clients.items()):
            if t - last > s.gcs_timeout_s:
                del self.clients[c]
                self._notes.append(f"mavlink: client {c[0]}:{c[1]} silent, gone")
        ms = max(0, int(t * 1000.0)) & 0xFFFFFFFF
        if _due(t, st.next_heartbeat):
            st.next_heartbeat = _next(t, st.next_heartbeat, s.heartbeat_hz)
            out += [(i, self.heartbeat(n)) for n, i in self.sysids.items()]
        if _due(t, st.next_stream):
            st.next_stream = _next(t, st.next_stream, s.stream_hz)
            for n, i in self.sysids.items():
                v = self.view(n)
                if v is None:
                    continue
                if v.attitude_reported is not None:
                    r, p, y = v.attitude_reported
                    out.append((i, mav.MAVLink_attitude_message(ms, r, p, y, 0.0, 0.0, 0.0)))
                if v.position is not None:
                    x, yy, z = world_to_ned(v.position)
                    vx, vy, vz = world_to_ned(v.velocity or (0.0, 0.0, 0.0))
                    out.append(
                        (i, mav.MAVLink_local_position_ned_message(ms, x, yy, z, vx, vy, vz))
                    )
        if _due(t, st.next_status):
            st.next_status = _next(t, st.next_status, s.status_hz)
            out += [(i, self.sys_status(t, n)) for n, i in self.sysids.items()]
        return out

    def heartbeat(self, name: str) -> Any:
        """`name`'s HEARTBEAT from the newest snapshot (see the module docstring)."""
        v = self.view(name)
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        mode = 0
        status = mav.MAV_STATE_UNINIT
        if v is not None:
            mode = CUSTOM_MODES.index(v.station_mode) if v.station_mode in CUSTOM_MODES else 0
            if v.armed:
                base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
            if v.station_mode != "idle":
                base |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
            status = system_status(v)
        return mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_GENERIC, base, mode, status, 3
        )

    def sys_status(self, t: float, name: str) -> Any:
        """`name`'s SYS_STATUS: sensors (gyro, accelerometer, attitude stabilisation, external
        position), the drop rate of its downlink since the last one [c%], bad frames so far."""
        v = self.view(name)
        sensors = (
            mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
            | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | mav.MAV_SYS_STATUS_SENSOR_VISION_POSITION
        )
        health = sensors
        rate, bad = 0, 0
        if v is not None:
            if v.mocap_age_s is None or (not v.setpoints_sent and v.station_mode != "idle"):
                health &= ~mav.MAV_SYS_STATUS_SENSOR_VISION_POSITION
            if v.vehicle_mode is None or v.vehicle_mode == "CALIBRATING":
                health &= ~(mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL)
            rate = self._drop_rate(t, name, v)
            bad = v.link.bad_frames
        return mav.MAVLink_sys_status_message(
            sensors, sensors, health, 0, 0xFFFF, -1, -1, rate, min(bad, 0xFFFF), 0, 0, 0, 0
        )

    def _drop_rate(self, t: float, name: str, v: VehicleView) -> int:
        c = self._stream.counts.setdefault(name, _LinkCount())
        bad = v.link.bad_frames
        if c.t is not None and t > c.t:
            d_bad = max(0, bad - c.bad)
            good = max(0.0, v.link.rx_frames_per_s * (t - c.t))
            c.rate = 0 if d_bad + good <= 0 else min(10000, round(1e4 * d_bad / (d_bad + good)))
        c.t, c.bad = t, bad
        return c.rate

    def _ack(self, sysid: int, command: int, result: int, client: tuple[int, int]) -> None:
        msg = mav.MAVLink_command_ack_message(command, result, 0, 0, client[0], client[1])
        self._out.append((sysid, msg))

    def _text(self, sysid: int, severity: int, text: str) -> None:
        self._text_id = self._text_id % 0xFFFF + 1
        self._out += [(sysid, m) for m in statustext(severity, text, self._text_id)]


def _due(t: float, at: float) -> bool:
    return t >= at - 1e-6  # ticks at k·dt in floating point land a hair early


def _next(t: float, at: float, hz: float) -> float:
    """The next time a stream at `hz` is due: on its own grid (no drift), unless far behind."""
    nxt = at + 1.0 / hz
    return nxt if nxt > t else t + 1.0 / hz


def system_status(v: VehicleView) -> int:
    """MAV_STATE of a vehicle from what the station sees (see the module docstring)."""
    if v.vehicle_mode is None:
        return int(mav.MAV_STATE_UNINIT)
    if v.failsafe == "MOTORS_OFF":
        return int(mav.MAV_STATE_EMERGENCY)
    if v.failsafe == "LEVEL_DESCEND" or v.link.state == "lost":
        return int(mav.MAV_STATE_CRITICAL)
    if v.vehicle_mode == "CALIBRATING":
        return int(mav.MAV_STATE_CALIBRATING)
    return int(mav.MAV_STATE_ACTIVE if v.armed else mav.MAV_STATE_STANDBY)
