"""The composed high-level (ground-station) controller of one vehicle, pure.

    PD (4.1) → a_des → small-angle inversion at measured yaw (4.2–4.4) → limits
      → thrust map (4.4) → body→IMU frame (4.5) → `Setpoint`

No clock, port or file: every input is an argument and the controller holds no state (the PD
law is memoryless), so `compute` is a function of its arguments and `params` only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from groundstation.control.errors import ControlError
from groundstation.control.frames import body_to_imu, wrap_angle, yaw_body_to_imu
from groundstation.control.inversion import G_STANDARD, AttitudeThrust, invert_small_angle
from groundstation.control.limits import Limits, Saturation, apply_limits
from groundstation.control.pd import ArrayLike3, PDGains, Vec3, floats3, pd_acceleration3
from groundstation.control.thrust_map import ThrustMap
from groundstation.protocol.messages import Setpoint


@dataclass(frozen=True)
class HLParams:
    """Everything the high-level controller of one vehicle needs, as data."""

    gains: PDGains
    mass_kg: float  # vehicle (or coupled-body) mass the inversion assumes [kg]
    thrust_map: ThrustMap
    limits: Limits = field(default_factory=Limits)
    g: float = G_STANDARD  # [m/s²]
    tilt_compensation: bool = False  # divide thrust by cos φ cos θ (not in the thesis)

    def __post_init__(self) -> None:
        if not (0.0 < self.mass_kg < math.inf):
            raise ControlError(f"mass_kg must be finite and > 0, got {self.mass_kg}")
        if not (0.0 < self.g < math.inf):
            raise ControlError(f"g must be finite and > 0, got {self.g}")


@dataclass(frozen=True)
class HLOutput:
    """One high-level tick's result (body frame, SI; thrust_us is the ESC pulse)."""

    a_des: Vec3  # PD output, inertial [m/s²]
    roll: float  # limited φ_des, body [rad]
    pitch: float  # limited θ_des, body [rad]
    thrust_n: float  # limited collective thrust [N]
    thrust_us: float  # ESC pulse for thrust_n [µs]
    saturation: Saturation  # which outputs were clipped
    unlimited: AttitudeThrust  # the inversion's output before limits
    yaw: float  # measured yaw used by the inversion, body [rad]
    yaw_sp: float  # yaw set point, body [rad]
    pos_sp: Vec3  # position set point [m]
    vel_sp: Vec3  # velocity set point [m/s]


class HighLevelController:
    """Position PD + small-angle inversion + limits + thrust map for one vehicle."""

    def __init__(self, params: HLParams) -> None:
        self.params = params

    def compute(
        self,
        pos: ArrayLike3,
        vel: ArrayLike3,
        yaw: float,
        pos_sp: ArrayLike3,
        vel_sp: ArrayLike3 | float = 0.0,
        yaw_sp: float = 0.0,
        acc_ff: ArrayLike3 | float = 0.0,
    ) -> HLOutput:
        """One tick. Inertial frame z up; pos [m], vel [m/s], yaw [rad], acc_ff [m/s²]."""
        p = self.params
        if not (math.isfinite(yaw) and math.isfinite(yaw_sp)):
            raise ControlError(f"yaw and yaw_sp must be finite, got {yaw}, {yaw_sp}")
        a = pd_acceleration3(p.gains, pos, vel, pos_sp, vel_sp, acc_ff)
        raw = invert_small_angle(a, yaw, p.mass_kg, p.g)
        cmd = raw
        if p.tilt_compensation:
            # Compensate with the angles that will actually be flown (after the tilt limit).
            lim, _ = apply_limits(raw, p.limits, p.thrust_map.thrust_full_n)
            cos_tilt = max(math.cos(lim.roll) * math.cos(lim.pitch), 1e-3)
            cmd = AttitudeThrust(raw.roll, raw.pitch, raw.thrust_n / cos_tilt)
        limited, sat = apply_limits(cmd, p.limits, p.thrust_map.thrust_full_n)
        return HLOutput(
            a_des=a,
            roll=limited.roll,
            pitch=limited.pitch,
            thrust_n=limited.thrust_n,
            thrust_us=p.thrust_map.pulse_from_thrust(limited.thrust_n),
            saturation=sat,
            unlimited=raw,
            yaw=yaw,
            yaw_sp=yaw_sp,
            pos_sp=floats3(pos_sp, "pos_sp"),
            vel_sp=floats3(vel_sp, "vel_sp"),
        )

    def to_setpoint(
        self,
        out: HLOutput,
        yaw_sp: float | None = None,
        yaw_meas: float | None = None,
        seq: int = 0,
    ) -> Setpoint:
        """Wire-level set point: IMU-frame angles (4.5) [rad, yaw wrapped to [−π, π)] and the
        ESC pulse. `yaw_sp`/`yaw_meas` default to the body yaws stored in `out`."""
        return to_setpoint(out, yaw_sp, yaw_meas, seq)


def to_setpoint(
    out: HLOutput, yaw_sp: float | None = None, yaw_meas: float | None = None, seq: int = 0
) -> Setpoint:
    """See `HighLevelController.to_setpoint`."""
    ysp = out.yaw_sp if yaw_sp is None else yaw_sp
    ymeas = out.yaw if yaw_meas is None else yaw_meas
    roll_i, pitch_i, yaw_i = body_to_imu(out.roll, out.pitch, ysp)
    return Setpoint(
        roll=roll_i,
        pitch=pitch_i,
        yaw=wrap_angle(yaw_i),
        thrust_us=out.thrust_us,
        yaw_mocap=wrap_angle(yaw_body_to_imu(ymeas)),
        seq=seq,
    )
