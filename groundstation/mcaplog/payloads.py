"""Builders for message payloads (plain dicts matching schemas.py). Pure functions."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from groundstation.control.highlevel import HLOutput
from groundstation.mcaplog.schemas.registry import LogLevel
from groundstation.protocol.messages import Setpoint

Quaternion = tuple[float, float, float, float]  # (x, y, z, w)
_cos, _sin = math.cos, math.sin
Floats = Sequence[float] | npt.NDArray[np.floating]  # a vector as tuple, list or numpy array


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> Quaternion:
    """Unit quaternion (x, y, z, w) of the Z-Y-X Euler rotation R = Rz(ψ) Ry(θ) Rx(φ)
    (body → inertial, THESIS-NOTES §1), with w >= 0."""
    # halves as Python floats (exact for numpy scalars; Python float arithmetic is faster)
    hr, hp, hy = float(roll) / 2, float(pitch) / 2, float(yaw) / 2
    cr, sr = _cos(hr), _sin(hr)
    cp, sp = _cos(hp), _sin(hp)
    cy, sy = _cos(hy), _sin(hy)
    w = cy * cp * cr + sy * sp * sr
    x = cy * cp * sr - sy * sp * cr
    y = cy * sp * cr + sy * cp * sr
    z = sy * cp * cr - cy * sp * sr
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    return (x, y, z, w)


def log_time_ns(t: float) -> int:
    """A log time in integer nanoseconds from seconds (times before 0 are logged at 0)."""
    return max(0, round(t * 1e9))


def timestamp(t_ns: int) -> dict[str, int]:
    """Foxglove time {sec, nsec} from integer nanoseconds (must be >= 0)."""
    if t_ns < 0:
        raise ValueError(f"Foxglove timestamps are unsigned; got {t_ns} ns")
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def timestamp_s(stamp: object) -> float | None:
    """Seconds from a Foxglove time written by `timestamp` (None if it is not one)."""
    if not isinstance(stamp, dict) or "sec" not in stamp:
        return None
    return float(stamp["sec"]) + float(stamp.get("nsec", 0)) * 1e-9


def _floats(v: Floats) -> list[float]:
    """The components as Python floats: one `tolist()` for a 1-D float array (the values
    `float(v[i])` would give), `float()` of each element otherwise."""
    if type(v) is np.ndarray and v.ndim == 1 and v.dtype.kind == "f":
        out: list[float] = v.tolist()
        return out
    return [float(x) for x in v]


def _floats3(v: Floats) -> list[float]:
    if len(v) != 3:
        raise ValueError(f"expected 3 components, got {len(v)}")
    return _floats(v)


def _xyz(v: Floats) -> dict[str, float]:
    x, y, z = _floats3(v)
    return {"x": x, "y": y, "z": z}


def pose_in_frame(
    t_ns: int,
    position: Floats,
    roll: float,
    pitch: float,
    yaw: float,
    frame_id: str = "world",
) -> dict[str, Any]:
    """foxglove.PoseInFrame from an inertial position [m] and Z-Y-X Euler angles [rad]."""
    qx, qy, qz, qw = quaternion_from_euler(roll, pitch, yaw)
    return {
        "timestamp": timestamp(t_ns),
        "frame_id": frame_id,
        "pose": {
            "position": _xyz(position),
            "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
        },
    }


def log_message(
    t_ns: int,
    message: str,
    level: LogLevel | int = LogLevel.INFO,
    name: str = "quadlink",
    file: str = "",
    line: int = 0,
) -> dict[str, Any]:
    """foxglove.Log."""
    return {
        "timestamp": timestamp(t_ns),
        "level": int(level),
        "message": message,
        "name": name,
        "file": file,
        "line": int(line),
    }


def vehicle_state(
    t: float,
    position: Floats,
    velocity: Floats,
    euler: Floats,
    body_rates: Floats,
    motor_speeds: Floats,
    coupled: bool | None = None,
) -> dict[str, Any]:
    """quadlink.VehicleState from SI values (euler = roll, pitch, yaw; rates = p, q, r)."""
    roll, pitch, yaw = _floats(euler[:3])
    p, q, r = _floats(body_rates[:3])
    out: dict[str, Any] = {
        "t": float(t),
        "position": _xyz(position),
        "velocity": _xyz(velocity),
        "euler": {"roll": roll, "pitch": pitch, "yaw": yaw},
        "body_rates": {"p": p, "q": q, "r": r},
        "motor_speeds": _floats(motor_speeds),
    }
    if coupled is not None:
        out["coupled"] = bool(coupled)
    return out


def setpoint(sp: Setpoint) -> dict[str, Any]:
    """quadlink.Setpoint from the protocol's decoded message."""
    return {
        "roll": sp.roll,
        "pitch": sp.pitch,
        "yaw": sp.yaw,
        "thrust_us": sp.thrust_us,
        "yaw_mocap": sp.yaw_mocap,
        "seq": sp.seq,
    }


def hl_command(
    a_des: Floats,
    roll: float,
    pitch: float,
    yaw: float,
    thrust_n: float,
    thrust_us: float,
    saturated: Mapping[str, bool],
    position_setpoint: Floats,
    velocity_setpoint: Floats | None = None,
) -> dict[str, Any]:
    """quadlink.HLCommand (body frame). `saturated` has roll, pitch, thrust_low, thrust_high."""
    out: dict[str, Any] = {
        "a_des": _xyz(a_des),
        "roll": float(roll),
        "pitch": float(pitch),
        "yaw": float(yaw),
        "thrust_n": float(thrust_n),
        "thrust_us": float(thrust_us),
        "saturated": {k: bool(saturated[k]) for k in ("roll", "pitch", "thrust_low",
                                                       "thrust_high")},
        "position_setpoint": _xyz(position_setpoint),
    }  # fmt: skip
    if velocity_setpoint is not None:
        out["velocity_setpoint"] = _xyz(velocity_setpoint)
    return out


def hl_command_from_output(out: HLOutput) -> dict[str, Any]:
    """quadlink.HLCommand from the high-level controller's output."""
    s = out.saturation
    return hl_command(
        a_des=out.a_des,
        roll=out.roll,
        pitch=out.pitch,
        yaw=out.yaw_sp,
        thrust_n=out.thrust_n,
        thrust_us=out.thrust_us,
        saturated={"roll": s.roll, "pitch": s.pitch, "thrust_low": s.thrust_low,
                   "thrust_high": s.thrust_high},
        position_setpoint=out.pos_sp,
        velocity_setpoint=out.vel_sp,
    )  # fmt: skip
