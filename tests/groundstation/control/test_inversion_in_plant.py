"""The ground station's small-angle inversion, checked against the real plant's acceleration.

This is the test that catches the thesis's printed roll formula: at ψ ≠ 0 the printed
φ = (a_x cψ − a_y sψ)/g sends the vehicle the wrong way; the corrected one does not.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emu.physics.dynamics import N_RIGID, PHI, PSI, THETA, derivative
from firmware_emu.physics.vehicles import HORC250, VehicleParams
from firmware_emu.sim.runner import hl_params_for
from groundstation.control.highlevel import HighLevelController
from groundstation.control.pd import PDGains


def _plant_accel(
    v: VehicleParams, roll: float, pitch: float, yaw: float, thrust_n: float
) -> np.ndarray:
    y = np.zeros(N_RIGID + v.n_rotors)
    y[PHI], y[THETA], y[PSI] = roll, pitch, yaw
    w = math.sqrt(thrust_n / (v.n_rotors * v.k_thrust))
    y[N_RIGID:] = w
    return derivative(v.with_drag((0.0, 0.0, 0.0)), y, np.full(v.n_rotors, w))[3:6]


@pytest.mark.parametrize("yaw", [0.0, 0.7, math.pi / 2, -2.0, 3.0])
@pytest.mark.parametrize("a_des", [(0.3, 0.0, 0.0), (0.0, 0.3, 0.0), (0.2, -0.25, 0.1)])
def test_inversion_yields_commanded_acceleration_in_plant(
    yaw: float, a_des: tuple[float, float, float]
) -> None:
    v = HORC250
    hl = HighLevelController(hl_params_for(v, PDGains(kp=(1.0, 1.0, 1.0), kd=(0.0, 0.0, 0.0))))
    # unit P gains, zero velocity: a_des = set point − position
    out = hl.compute((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw, a_des, yaw_sp=yaw)
    acc = _plant_accel(v, out.roll, out.pitch, yaw, out.thrust_n)
    a = np.asarray(a_des)
    # first-order accurate: the residual is second order in the tilt (~1e-3 m/s² here)
    assert np.linalg.norm(acc - a) < 0.02 * np.linalg.norm(a) + 2e-3
    # and the horizontal direction is right to within a degree
    ang = math.atan2(acc[1], acc[0]) - math.atan2(a[1], a[0])
    if np.linalg.norm(a[:2]) > 0:
        assert abs(math.remainder(ang, 2 * math.pi)) < math.radians(1.0)


def test_printed_roll_formula_fails_in_plant_at_nonzero_yaw() -> None:
    v = HORC250
    g, yaw = 9.81, math.pi / 2
    ax, ay = 0.3, 0.0
    pitch = (ax * math.cos(yaw) + ay * math.sin(yaw)) / g
    roll_printed = (ax * math.cos(yaw) - ay * math.sin(yaw)) / g
    acc = _plant_accel(v, roll_printed, pitch, yaw, v.mass_kg * g)
    # at ψ = 90° the printed roll asks for no tilt at all: the vehicle does not accelerate
    assert np.linalg.norm(acc[:2] - [ax, ay]) > 0.5 * math.hypot(ax, ay)
