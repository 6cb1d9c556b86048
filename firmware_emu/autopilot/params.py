"""Autopilot parameters as data, and gains tuned per vehicle (THESIS-NOTES §6).

All angles and rates are in the IMU frame (FRD, THESIS-NOTES eq. 4.5). Gains of the PI rate
loop are in ESC microseconds: ``u [µs] = K_P [µs/(rad/s)] · e_rate + K_I [µs/rad] · ∫ e_rate dt``.

`autopilot_params_for` derives the gains from the vehicle model: the control effectiveness
``b`` (angular acceleration per µs of axis command, linearised at hover) sets the rate P gain
for a chosen rate-loop crossover ``ω_c`` (``K_P = ω_c / b``), the integral zero sits a fixed
ratio below ``ω_c`` and the angle P gain a fixed ratio below ``ω_c``. The crossover is capped by
the motor lag (``ω_c ≤ 0.55/τ_m``) and the loop rate. The ratios were tuned in closed loop on
HORC250 and LUUKKONEN2011 (tests/firmware_emu/autopilot/test_autopilot_closed_loop.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from firmware_emu.physics.vehicles import VehicleParams, mixer_imu

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class AutopilotParams:
    """Gains, limits and timings of the onboard controller. Units in the comments."""

    mixer: tuple[tuple[float, ...], ...]  # n_rotors × (roll, pitch, yaw), IMU frame [-]
    rate_hz: float = 200.0  # control loop rate [Hz] (thesis: 170–270 Hz)
    angle_p: Vec3 = (5.0, 5.0, 2.5)  # angle error → rate setpoint [1/s]
    rate_limit_rad_s: Vec3 = (3.5, 3.5, 1.5)  # rate setpoint limits [rad/s]
    rate_p_us: Vec3 = (18.0, 18.0, 70.0)  # rate P gain [µs/(rad/s)]
    rate_i_us: Vec3 = (40.0, 40.0, 150.0)  # rate I gain [µs/rad]
    integrator_limit_us: Vec3 = (100.0, 100.0, 100.0)  # |I term| limit [µs]
    output_limit_us: Vec3 = (300.0, 300.0, 200.0)  # |axis command| limit before mixing [µs]
    tilt_limit_rad: float = math.radians(30.0)  # roll/pitch setpoints are clamped to ±this [rad]
    gyro_range_rad_s: float = math.radians(2000.0)  # MPU-6000 full scale; readings clipped [rad/s]
    pulse_min_us: float = 1100.0  # armed output floor (ESC idle) [µs]
    pulse_max_us: float = 2000.0  # armed output ceiling [µs]
    pulse_off_us: float = 1000.0  # output when disarmed or motors off [µs]
    arm_thrust_max_us: float = 1150.0  # refuse ARM if the latest setpoint's thrust is above [µs]
    setpoint_thrust_min_us: float = 1000.0  # setpoints with thrust outside are invalid [µs]
    setpoint_thrust_max_us: float = 2000.0  # [µs]
    calibration_delay_s: float = 40.0  # wait after boot for the IMU bias to settle [s] (§6)
    calibration_window_s: float = 1.0  # averaging window for offsets and gyro biases [s]
    failsafe_descend_after_s: float = 0.5  # no valid setpoint for this long → level, descend [s]
    failsafe_off_after_s: float = 2.0  # no valid setpoint for this long → motors off [s]
    descent_pulse_us: float = 1550.0  # collective in "level and descend" (a little below hover)

    def __post_init__(self) -> None:
        rows = {len(row) for row in self.mixer}
        if not self.mixer or rows != {3}:
            raise ValueError("mixer must be n_rotors rows of (roll, pitch, yaw); use mixer_imu()")
        if not self.pulse_off_us <= self.pulse_min_us < self.pulse_max_us:
            raise ValueError("need pulse_off_us <= pulse_min_us < pulse_max_us")
        if not 0.0 < self.failsafe_descend_after_s < self.failsafe_off_after_s:
            raise ValueError("need 0 < failsafe_descend_after_s < failsafe_off_after_s")
        if self.rate_hz <= 0.0 or self.calibration_window_s <= 0.0:
            raise ValueError("rate_hz and calibration_window_s must be positive")

    @property
    def n_rotors(self) -> int:
        return len(self.mixer)

    @property
    def dt(self) -> float:
        """Nominal loop period [s]."""
        return 1.0 / self.rate_hz


def control_effectiveness(vehicle: VehicleParams, mixer: np.ndarray) -> np.ndarray:
    """Angular acceleration per µs of (roll, pitch, yaw) command, IMU frame, at hover [rad/s²/µs].

    A command ``u`` moves rotor i's pulse by ``mixer[i]·u``; at hover speed ``ω_h`` that changes
    its thrust by ``2 k_T ω_h (dω/dpulse)`` per µs and its reaction torque likewise with ``k_τ``.
    IMU roll = body roll, IMU pitch = −body pitch, IMU yaw = −body yaw.
    """
    motor = vehicle.motor
    domega = motor.omega_max_rad_s / (motor.pulse_max_us - motor.pulse_min_us)
    w = vehicle.hover_omega_rad_s
    d_thrust = 2.0 * vehicle.k_thrust * w * domega  # [N/µs]
    d_torque = 2.0 * vehicle.k_torque * w * domega  # [N·m/µs]
    xs = np.array([r.position_m[0] for r in vehicle.rotors])
    ys = np.array([r.position_m[1] for r in vehicle.rotors])
    spins = np.array([float(r.spin) for r in vehicle.rotors])
    ixx, iyy, izz = vehicle.inertia_kg_m2
    b_roll = float(np.sum(ys * mixer[:, 0])) * d_thrust / ixx  # Mx = Σ y_i T_i
    b_pitch = float(np.sum(xs * mixer[:, 1])) * d_thrust / iyy  # −My = Σ x_i T_i
    b_yaw = float(np.sum(-spins * mixer[:, 2])) * d_torque / izz  # −Mz = −Σ s_i τ_i
    return np.array([b_roll, b_pitch, b_yaw])


# Design ratios (tuned in closed loop, see module docstring).
_RATE_CROSSOVER_MAX = 22.0  # roll/pitch rate-loop crossover cap [rad/s] (200 Hz loop)
_LAG_CROSSOVER = 0.55  # ω_c ≤ this / τ_motor [-]
_YAW_CROSSOVER_RATIO = 0.7  # yaw rate-loop crossover relative to roll/pitch [-]
_INTEGRAL_RATIO = 2.0  # roll/pitch K_I / K_P [1/s]
_YAW_INTEGRAL_RATIO = 1.0  # yaw K_I / K_P [1/s] (a larger one leaves a slow tail)
_ANGLE_RATIO = 0.3  # angle P gain / rate crossover [-]
_YAW_ANGLE_RATIO = 0.45  # yaw angle P gain / yaw rate crossover [-]
_DESCENT_MARGIN_US = 15.0  # descent pulse below hover (≈ 5 % less thrust than weight) [µs]


def autopilot_params_for(vehicle: VehicleParams, **overrides: Any) -> AutopilotParams:
    """Tuned `AutopilotParams` for ``vehicle``; keyword overrides replace any field."""
    mixer = mixer_imu(vehicle.rotors)
    b = control_effectiveness(vehicle, mixer)
    if np.any(b <= 0.0):
        raise ValueError(f"mixer of {vehicle.name!r} does not give positive authority: {b}")
    tau = vehicle.motor.time_constant_s
    wc = _RATE_CROSSOVER_MAX if tau <= 0.0 else min(_RATE_CROSSOVER_MAX, _LAG_CROSSOVER / tau)
    wc_axes = np.array([wc, wc, _YAW_CROSSOVER_RATIO * wc])
    kp = wc_axes / b
    ki = np.array([_INTEGRAL_RATIO, _INTEGRAL_RATIO, _YAW_INTEGRAL_RATIO]) * kp
    angle_ratio = np.array([_ANGLE_RATIO, _ANGLE_RATIO, _YAW_ANGLE_RATIO])
    angle_p = angle_ratio * wc_axes

    def v3(a: np.ndarray) -> Vec3:
        return (float(a[0]), float(a[1]), float(a[2]))

    base = AutopilotParams(
        mixer=tuple(tuple(float(x) for x in row) for row in mixer),
        angle_p=v3(angle_p),
        rate_p_us=v3(kp),
        rate_i_us=v3(ki),
        descent_pulse_us=vehicle.hover_pulse_us - _DESCENT_MARGIN_US,
    )
    return replace(base, **overrides) if overrides else base
