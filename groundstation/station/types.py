"""The ground station's per-vehicle data: modes, options, tracks and what a tick decided."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from groundstation.control.downwash import DownwashMap
from groundstation.control.highlevel import HLOutput
from groundstation.control.trim import TrimParams
from groundstation.protocol.messages import Command, Setpoint
from groundstation.station.errors import StationError
from groundstation.station.estimation import AlphaBetaParams

BRAKE_MAX_M = 0.4  # farthest braking set point at coupling [m] (0.4 m/s target, kd/kp 1.5)


class StationMode(enum.Enum):
    IDLE = "idle"  # level, motors at idle pulse: the state in which the vehicle can be armed
    HOLD = "hold"  # hold the position where the mode was entered
    GOTO = "goto"  # fly to the operator's set point (optionally moving at a set velocity)
    LAND = "land"  # descend at a fixed rate to the ground, then idle
    INTERCEPT = "intercept"  # chase another vehicle and dock on it from above (3.25)
    COUPLED = "coupled"  # part of a coupled stack, flown by the joint controller


@dataclass(frozen=True)
class StationConfig:
    idle_pulse_us: float = 1100.0  # pulse sent in IDLE [µs]
    land_speed_m_s: float = 0.4  # descent rate of the landing reference [m/s]
    landed_height_m: float = 0.04  # below this (and slow) a landing is done [m]
    filter: AlphaBetaParams = field(default_factory=AlphaBetaParams)
    trim: TrimParams | None = None  # integral trim; None: the thesis's PD only
    downwash: DownwashMap | None = None  # thrust feed-forward under other vehicles; None: off


@dataclass(frozen=True)
class Track:
    """What the station knows of one vehicle this tick (estimates, inertial, SI)."""

    t: float
    pos: np.ndarray
    vel: np.ndarray
    yaw: float


@dataclass(frozen=True)
class StationTick:
    """What one tick decided, for the link and for the log."""

    t: float
    mode: StationMode
    setpoint: Setpoint
    hl: HLOutput | None  # None in IDLE
    pos_est: tuple[float, float, float]
    vel_est: tuple[float, float, float]
    events: tuple[str, ...] = ()
    commands: tuple[Command, ...] = ()  # to send before the setpoint (e.g. KILL)


def finite3(v: tuple[float, float, float] | np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise StationError(f"{name} must be three finite numbers, got {v!r}")
    return a
