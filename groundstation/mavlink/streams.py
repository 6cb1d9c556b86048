"""What the bridge reports of each vehicle, periodically: HEARTBEAT and SYS_STATUS at 1 Hz,
ATTITUDE and LOCAL_POSITION_NED at `stream_hz`, from the runtime's newest snapshot. Pure.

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

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import common as mav

from groundstation.bus import VehicleView
from groundstation.mavlink.frames import world_to_ned
from groundstation.mavlink.replies import Outgoing
from groundstation.mavlink.settings import BridgeSettings

CUSTOM_MODES = ("idle", "hold", "goto", "land", "intercept", "coupled")  # custom_mode = index

Views = Callable[[str], VehicleView | None]


@dataclass
class _LinkCount:
    t: float | None = None
    bad: int = 0
    rate: int = 0  # drop_rate_comm [c%]


@dataclass
class _Schedule:
    next_heartbeat: float = 0.0
    next_stream: float = 0.0
    next_status: float = 0.0
    counts: dict[str, _LinkCount] = field(default_factory=dict)


class TelemetryStreams:
    """Owns the streams' schedule and each vehicle's link count (for drop_rate_comm)."""

    def __init__(self, sysids: Mapping[str, int], settings: BridgeSettings) -> None:
        self.sysids = dict(sysids)
        self.settings = settings
        self._s = _Schedule()

    def poll(self, t: float, view: Views) -> list[Outgoing]:
        """The periodic messages due at `t`."""
        out: list[Outgoing] = []
        s, st = self.settings, self._s
        ms = max(0, int(t * 1000.0)) & 0xFFFFFFFF
        if _due(t, st.next_heartbeat):
            st.next_heartbeat = _next(t, st.next_heartbeat, s.heartbeat_hz)
            out += [(i, heartbeat(view(n))) for n, i in self.sysids.items()]
        if _due(t, st.next_stream):
            st.next_stream = _next(t, st.next_stream, s.stream_hz)
            for n, i in self.sysids.items():
                v = view(n)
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
            out += [(i, self.sys_status(t, n, view(n))) for n, i in self.sysids.items()]
        return out

    def sys_status(self, t: float, name: str, v: VehicleView | None) -> Any:
        """`name`'s SYS_STATUS: sensors (gyro, accelerometer, attitude stabilisation, external
        position), the drop rate of its downlink since the last one [c%], bad frames so far."""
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
        c = self._s.counts.setdefault(name, _LinkCount())
        bad = v.link.bad_frames
        if c.t is not None and t > c.t:
            d_bad = max(0, bad - c.bad)
            good = max(0.0, v.link.rx_frames_per_s * (t - c.t))
            c.rate = 0 if d_bad + good <= 0 else min(10000, round(1e4 * d_bad / (d_bad + good)))
        c.t, c.bad = t, bad
        return c.rate


def heartbeat(v: VehicleView | None) -> Any:
    """A vehicle's HEARTBEAT from its newest view (see the module docstring)."""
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


def _due(t: float, at: float) -> bool:
    return t >= at - 1e-6  # ticks at k·dt in floating point land a hair early


def _next(t: float, at: float, hz: float) -> float:
    """The next time a stream at `hz` is due: on its own grid (no drift), unless far behind."""
    nxt = at + 1.0 / hz
    return nxt if nxt > t else t + 1.0 / hz
