"""The ground station's per-vehicle high-level tick, pure.

    MocapFrame (t, position, yaw) ─► alpha-beta velocity ─► mode logic ─► HighLevelController
      ─► Setpoint (IMU frame, thrust pulse)

Time and inputs are arguments; nothing here reads a clock or a port. The real-time runtime
and the lockstep simulator call the same `VehicleStation.tick`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from groundstation.control.frames import wrap_angle, yaw_body_to_imu
from groundstation.control.highlevel import HighLevelController, HLOutput, HLParams
from groundstation.estimation import AlphaBetaFilter, AlphaBetaParams
from groundstation.mocap import MocapFrame
from groundstation.protocol.messages import Setpoint


class StationError(ValueError):
    """A refused operator request; the message says what to change."""


class Mode(enum.Enum):
    IDLE = "idle"  # level, motors at idle pulse: the state in which the vehicle can be armed
    HOLD = "hold"  # hold the position where the mode was entered
    GOTO = "goto"  # fly to the operator's set point
    LAND = "land"  # descend at a fixed rate to the ground, then idle


@dataclass(frozen=True)
class StationConfig:
    idle_pulse_us: float = 1100.0  # pulse sent in IDLE [µs]
    land_speed_m_s: float = 0.4  # descent rate of the landing reference [m/s]
    landed_height_m: float = 0.04  # below this (and slow) a landing is done [m]
    filter: AlphaBetaParams = field(default_factory=AlphaBetaParams)


@dataclass(frozen=True)
class StationTick:
    """What one tick decided, for the link and for the log."""

    t: float
    mode: Mode
    setpoint: Setpoint
    hl: HLOutput | None  # None in IDLE
    pos_est: tuple[float, float, float]
    vel_est: tuple[float, float, float]
    events: tuple[str, ...] = ()


def _finite3(v: tuple[float, float, float] | np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise StationError(f"{name} must be three finite numbers, got {v!r}")
    return a


class VehicleStation:
    """High-level state of one vehicle: estimate, mode, set point, sequence numbers."""

    def __init__(self, name: str, hl_params: HLParams, config: StationConfig | None = None) -> None:
        self.name = name
        self.controller = HighLevelController(hl_params)
        self.config = config or StationConfig()
        self.filter = AlphaBetaFilter(self.config.filter)
        self.mode = Mode.IDLE
        self.pos_sp = np.zeros(3)
        self.yaw_sp = 0.0
        self.seq = 0
        self._pending: list[str] = []
        self._land_z: float | None = None
        self._land_t = 0.0
        self._last_yaw = 0.0

    # -- operator requests -------------------------------------------------------------
    def goto(self, position: tuple[float, float, float] | np.ndarray, yaw: float = 0.0) -> None:
        pos = _finite3(position, "position")
        if not math.isfinite(yaw):
            raise StationError(f"yaw must be finite, got {yaw!r}")
        if pos[2] < 0.0:
            raise StationError(f"altitude must be >= 0 m, got {pos[2]:.3f} m")
        self.pos_sp = pos
        self.yaw_sp = wrap_angle(yaw)
        self._set_mode(Mode.GOTO, f"goto ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f}) m")

    def hold(self) -> None:
        self.pos_sp = self.filter.pos.copy()
        self._set_mode(Mode.HOLD, "hold at current position")

    def land(self) -> None:
        self._land_z = None
        self._set_mode(Mode.LAND, "land")

    def idle(self) -> None:
        self._set_mode(Mode.IDLE, "idle")

    def _set_mode(self, mode: Mode, why: str) -> None:
        if mode != self.mode:
            self._pending.append(f"{self.name}: mode {self.mode.value} -> {mode.value} ({why})")
        else:
            self._pending.append(f"{self.name}: {why}")
        self.mode = mode

    # -- the tick ------------------------------------------------------------------------
    def tick(self, t: float, frame: MocapFrame | None) -> StationTick:
        """One high-level step at time t with the newest motion-capture frame (or none)."""
        if frame is not None and frame.valid:
            pos, vel = self.filter.update(frame.t, np.asarray(frame.position))
            yaw = frame.yaw
        else:
            pos, vel = self.filter.predict(t)
            yaw = self._last_yaw
        self._last_yaw = yaw
        self.seq = (self.seq + 1) & 0xFFFF
        hl: HLOutput | None = None
        if self.mode is Mode.IDLE:
            sp = Setpoint(
                roll=0.0,
                pitch=0.0,
                yaw=wrap_angle(yaw_body_to_imu(yaw)),
                thrust_us=self.config.idle_pulse_us,
                yaw_mocap=wrap_angle(yaw_body_to_imu(yaw)),
                seq=self.seq,
            )
        else:
            target, vel_sp = self._reference(t, pos, vel)
            hl = self.controller.compute(pos, vel, yaw, target, vel_sp, self.yaw_sp)
            sp = self.controller.to_setpoint(hl, seq=self.seq)
        events = tuple(self._pending)
        self._pending.clear()
        return StationTick(
            t=t,
            mode=self.mode,
            setpoint=sp,
            hl=hl,
            pos_est=(float(pos[0]), float(pos[1]), float(pos[2])),
            vel_est=(float(vel[0]), float(vel[1]), float(vel[2])),
            events=events,
        )

    def _reference(
        self, t: float, pos: np.ndarray, vel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.mode is not Mode.LAND:
            return self.pos_sp, np.zeros(3)
        cfg = self.config
        if self._land_z is None:
            self._land_z = float(pos[2])
            self._land_t = t
            self.pos_sp = pos.copy()
        z_ref = max(0.0, self._land_z - cfg.land_speed_m_s * (t - self._land_t))
        target = np.array([self.pos_sp[0], self.pos_sp[1], z_ref])
        vz = -cfg.land_speed_m_s if z_ref > 0.0 else 0.0
        if pos[2] < cfg.landed_height_m and abs(vel[2]) < 0.2 and z_ref == 0.0:
            self._set_mode(Mode.IDLE, "landed")
        return target, np.array([0.0, 0.0, vz])
