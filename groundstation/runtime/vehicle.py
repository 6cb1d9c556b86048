"""Per-vehicle state of the runtime core and what is derived from it (log records, UI views).

Pure data and functions; `StationCore` (runtime_core.py) owns one `VehicleState` per vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from groundstation.bus import LinkView, UiRequest, VehicleView
from groundstation.mcaplog.topics import VehicleTopics
from groundstation.mocap.frame import MocapFrame
from groundstation.protocol import v2
from groundstation.protocol.codecs import codec_for
from groundstation.protocol.messages import Command, Telemetry
from groundstation.runtime.links import CONNECTED, CONNECTING, LOST
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.silence import FrameWatch
from groundstation.runtime.stats import LatencyTracker, RateMeter, downlink_floor_s
from groundstation.scenarios.runner import schedule_view
from groundstation.station.config import VehicleConfig
from groundstation.station.types import StationMode, StationTick
from groundstation.station.vehicle import VehicleStation

TELEMETRY_FRAME_BYTES = v2.frame_len(v2.MsgId.TELEMETRY)


@dataclass(frozen=True)
class VehiclePort:
    """Which port a vehicle is on, and its protocol."""

    name: str
    url: str
    protocol: str = "v2"  # "v1" (thesis: set points only) or "v2"
    radio_key: str | None = None  # key file: seal the uplink (authenticated v2 frames)


@dataclass(frozen=True)
class LogRecord:
    topic: str
    t: float  # runtime clock [s]
    payload: dict[str, Any]


@dataclass
class Pending:
    command: Command
    sent_t: float
    tries: int
    request_id: int | None


@dataclass
class PendingRequest:
    request: UiRequest
    parts: set[str]
    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def xyz(v: Any) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def t3(v: Any) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def raw_payload(t: float, data: bytes) -> dict[str, Any]:
    return {"t": t, "n": len(data), "hex": data.hex()}


def request_payload(req: UiRequest) -> dict[str, Any]:
    """A request as plain JSON-able data (for the log)."""
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(req).items()}


class VehicleState:
    """Everything the core keeps per vehicle besides its `VehicleStation`."""

    def __init__(
        self, cfg: VehicleConfig, link: VehiclePort, s: RuntimeSettings, auth: Any = None
    ) -> None:
        """``auth``: the `AuthEncoder` that seals this vehicle's uplink (the shell makes it from
        ``link.radio_key`` and the wall clock), None for plain v2/v1 frames."""
        self.cfg = cfg
        self.name = cfg.name
        self.url = link.url
        self.protocol = link.protocol
        self.authenticated = auth is not None
        codec = codec_for(link.protocol, "ground", auth)
        self.encoder = codec.encoder
        self.decoder = codec.decoder
        self.topics = VehicleTopics.of(cfg.name)
        self.link_state = CONNECTING
        self.watch = FrameWatch(s.link_timeout_s)  # an open port's vehicle gone quiet
        self.reconnects = 0
        self.dropped = 0
        self.last_error = ""
        self.telemetry: Telemetry | None = None
        self.telemetry_t: float | None = None
        self.armed = False  # from telemetry, or from an accepted ARM/DISARM/KILL since
        self.heartbeat_t: float | None = None
        self.latency = LatencyTracker(
            downlink_floor_s(TELEMETRY_FRAME_BYTES, s.baud, s.radio), seq_mask=0xFF
        )
        self.rx_frames, self.tx_frames = RateMeter(), RateMeter()
        self.rx_bytes, self.tx_bytes = RateMeter(), RateMeter()
        self.rx_last_t: float | None = None
        self.frame: MocapFrame | None = None  # newest, not yet given to the station
        self.last_frame: MocapFrame | None = None
        self.last_frame_rx: float | None = None
        self.mocap_frames = RateMeter(window_s=1.0)  # frames/s over the last second
        self.out = bytearray()
        self.pending: dict[int, Pending] = {}
        self.cmd_seq = 0
        self.last_tick: StationTick | None = None
        self.last_sent_tick: StationTick | None = None
        self.stale = False
        self.prev_mode: StationMode = StationMode.IDLE
        self.hb_seq = 0

    def connected(self) -> bool:
        return self.link_state == CONNECTED

    def shown_link_state(self) -> str:
        """The port's state, or lost while the port is open but the vehicle is silent."""
        return LOST if self.link_state == CONNECTED and self.watch.silent else self.link_state

    def mocap_age(self, t: float) -> float | None:
        """Seconds since the newest frame arrived, at ``t``; 0 for one that arrived after ``t``
        (the tick's time is taken before the input that comes in during it)."""
        return None if self.last_frame_rx is None else max(0.0, t - self.last_frame_rx)

    def height(self) -> float | None:
        return None if self.last_frame is None else self.last_frame.position[2]


def autopilot_payload(t: float, m: Telemetry) -> dict[str, Any]:
    """The /<vehicle>/autopilot record of a telemetry frame received at t."""
    return {
        "t": t,
        "vehicle_t": m.t,
        "mode": m.mode.name,
        "led_on": m.led_on,
        "calibration_remaining_s": m.calibration_remaining_s,
        "armed": m.armed,
        "failsafe_stage": m.failsafe.name,
        "attitude": list(m.attitude),
        "rates": list(m.rates),
        "pulses_us": list(m.pulses_us),
        "loop_rate_hz": m.loop_rate_hz,
        "frames_good": m.frames_good,
        "frames_bad": m.frames_bad,
        "bytes_skipped": m.bytes_skipped,
        "last_seq": m.last_seq,
        "last_seq_t": m.last_seq_t,
        "reset_cause": m.reset_cause.name,
    }


def station_payload(
    t: float, tk: StationTick, st: VehicleStation, sent: bool, age: float | None
) -> dict[str, Any]:
    """The /<vehicle>/station record of one tick."""
    g = st.gains_in_force
    return {
        "t": t,
        "mode": tk.mode.value,
        "position_estimate": xyz(tk.pos_est),
        "velocity_estimate": xyz(tk.vel_est),
        "position_setpoint": xyz(st.pos_sp),
        "reference": xyz(st.reference_pos),
        "yaw_setpoint": st.yaw_sp,
        "sent": sent,
        "mocap_age_s": age,
        "gain_stage": None
        if st.scheduler is None
        else f"{st.scheduler.schedule.name}/{st.scheduler.stage.name}",
        "gains": {"kp": list(g.kp), "kd": list(g.kd)},
    }


def link_stats(t: float, v: VehicleState) -> dict[str, Any]:
    """The /<vehicle>/link record."""
    p50, p99 = v.latency.percentiles()
    c = None if v.decoder is None else getattr(v.decoder, "counters", None)
    return {
        "t": t,
        "url": v.url,
        "state": v.shown_link_state(),
        "protocol": v.protocol,
        "bytes_tx": v.tx_bytes.total,
        "bytes_rx": v.rx_bytes.total,
        "frames_ok": 0 if c is None else c.frames_ok,
        "frames_bad": 0 if c is None else c.frames_bad,
        "latency_s": p50,
        "latency_p99_s": p99,
        "latency_samples": v.latency.matched,
        "rx_frames_per_s": v.rx_frames.rate(t),
        "tx_frames_per_s": v.tx_frames.rate(t),
        "rx_bytes_per_s": v.rx_bytes.rate(t),
        "tx_bytes_per_s": v.tx_bytes.rate(t),
        "reconnects": v.reconnects,
        "dropped_bytes": v.dropped,
    }


def vehicle_view(t: float, v: VehicleState, st: VehicleStation, baud: int) -> VehicleView:
    """What the UI shows of one vehicle."""
    p50, p99 = v.latency.percentiles()
    c = None if v.decoder is None else getattr(v.decoder, "counters", None)
    link = LinkView(
        url=v.url,
        state=v.shown_link_state(),
        protocol=v.protocol,
        rx_frames_per_s=v.rx_frames.rate(t),
        tx_frames_per_s=v.tx_frames.rate(t),
        bad_frames=0 if c is None else int(c.frames_bad),
        vehicle_bad_frames=None if v.telemetry is None else v.telemetry.frames_bad,
        latency_p50_s=p50,
        latency_p99_s=p99,
        rx_bytes_per_s=v.rx_bytes.rate(t),
        tx_bytes_per_s=v.tx_bytes.rate(t),
        budget_bytes_per_s=baud / 10.0,
        reconnects=v.reconnects,
        rx_silent_s=None if v.rx_last_t is None else t - v.rx_last_t,
        dropped_bytes=v.dropped,
        last_error=v.last_error,
    )
    tl = v.telemetry
    tk = v.last_sent_tick
    f = v.last_frame
    sp = None if tk is None else tk.setpoint
    hl = None if tk is None else tk.hl
    return VehicleView(
        name=v.name,
        station_mode=st.mode.value,
        link=link,
        vehicle_mode=None if tl is None else tl.mode.name,
        led_on=None if tl is None else tl.led_on,
        calibration_remaining_s=None if tl is None else tl.calibration_remaining_s,
        armed=None if tl is None else v.armed,
        failsafe=None if tl is None else tl.failsafe.name,
        attitude_reported=None if tl is None else tl.attitude,
        pulses_us=None if tl is None else tuple(tl.pulses_us),
        telemetry_age_s=None if v.telemetry_t is None else max(0.0, t - v.telemetry_t),
        position=None if f is None else t3(f.position),
        velocity=None if f is None else t3(st.filter.vel),
        yaw=None if f is None else f.yaw,
        # idle has no set point: report where the vehicle is, not a stale (0, 0, 0)
        position_sp=t3(f.position)
        if st.mode is StationMode.IDLE and f is not None
        else t3(st.pos_sp),
        yaw_sp=float(st.yaw_sp),
        attitude_cmd=None if sp is None else (sp.roll, sp.pitch, sp.yaw),
        thrust_cmd_n=None if hl is None else hl.thrust_n,
        thrust_cmd_us=None if sp is None else sp.thrust_us,
        saturated=bool(hl is not None and hl.saturation.any),
        mocap_age_s=v.mocap_age(t),
        mocap_rate_hz=None if v.last_frame_rx is None else v.mocap_frames.rate(t),
        reference_position=t3(st.reference_pos),
        setpoints_sent=not v.stale and v.connected(),
        schedule=schedule_view(t, st),
        reset_cause=None if tl is None else tl.reset_cause.name,
    )
