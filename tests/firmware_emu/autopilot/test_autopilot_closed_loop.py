"""Autopilot + IMU + rigid-body plant in lockstep: attitude steps, disturbance, failsafe descent.

The ground station is replaced by a 20 Hz setpoint stream carrying the true yaw as the
motion-capture yaw. Attitude is measured on the plant's truth, in the IMU frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.params import autopilot_params_for
from firmware_emu.autopilot.types import AutopilotMode, FailsafeStage
from firmware_emu.physics.dynamics import PHI, PSI, THETA, VZ, Plant, Z
from firmware_emu.physics.imu import Imu, ImuParams
from firmware_emu.physics.vehicles import HORC250, LUUKKONEN2011, VehicleParams
from groundstation.protocol.messages import Command, CommandKind, Setpoint

DEG = math.pi / 180.0
DT = 0.005  # 200 Hz autopilot
SP_EVERY = 10  # setpoints at 20 Hz


def imu_frame(state: np.ndarray) -> np.ndarray:
    return np.array([state[PHI], -state[THETA], -state[PSI]])


@dataclass
class Run:
    t: np.ndarray  # since the step [s]
    att: np.ndarray  # true attitude, IMU frame, (n, 3) [rad]
    pulses: np.ndarray  # (n, n_rotors) [µs]
    plant: Plant
    ap: Autopilot
    t_end: float  # absolute time of the last loop [s]


def fly(
    vehicle: VehicleParams,
    target: tuple[float, float, float],
    imu_params: ImuParams,
    seed: int = 0,
    duration: float = 2.5,
    m_ext: tuple[float, float, float] = (0.0, 0.0, 0.0),
    **overrides: float,
) -> Run:
    """Calibrate on the ground-level hover state (plant frozen), arm, then step the setpoint."""
    params = autopilot_params_for(vehicle, **overrides)
    ap = Autopilot(params)
    imu = Imu(imu_params, np.random.default_rng(seed))
    plant = Plant(vehicle, Plant.hover_state(vehicle, z=1.0))
    plant.m_ext = np.array(m_ext)
    t, k = 0.0, 0
    while ap.mode is AutopilotMode.CALIBRATING:  # the vehicle sits still, as on a flat surface
        t = k * DT
        ap.step(t, imu.sample(t, plant.state))
        k += 1
    ap.handle_setpoint(t, Setpoint(0.0, 0.0, 0.0, 1100.0, 0.0))
    assert ap.handle_command(t, Command(CommandKind.ARM)).accepted
    hover = vehicle.hover_pulse_us
    t0 = t
    ts, atts, outs = [], [], []
    for j in range(round(duration / DT)):
        t = t0 + (j + 1) * DT
        if j % SP_EVERY == 0:
            yaw_mocap = float(imu_frame(plant.state)[2])
            ap.handle_setpoint(t, Setpoint(*target, hover, yaw_mocap, seq=j))
        pulses = ap.step(t, imu.sample(t, plant.state))
        plant.step(pulses, DT)
        ts.append(t - t0)
        atts.append(imu_frame(plant.state))
        outs.append(pulses)
    return Run(np.array(ts), np.array(atts), np.array(outs), plant, ap, t)


def settling_time(t: np.ndarray, y: np.ndarray, target: float, tol: float) -> float:
    outside = np.nonzero(np.abs(y - target) > tol)[0]
    return 0.0 if outside.size == 0 else float(t[outside[-1]])


STEPS = [(0, 10 * DEG), (1, 10 * DEG), (2, 30 * DEG)]
IMUS = {"ideal": ImuParams.ideal(), "biased_calibrated": ImuParams()}


@pytest.mark.parametrize("vehicle", [HORC250, LUUKKONEN2011], ids=lambda v: v.name)
@pytest.mark.parametrize("axis,size", STEPS, ids=["roll10", "pitch10", "yaw30"])
@pytest.mark.parametrize("imu_kind", list(IMUS))
def test_attitude_step_settles_without_steady_error(
    vehicle: VehicleParams, axis: int, size: float, imu_kind: str
) -> None:
    target = [0.0, 0.0, 0.0]
    target[axis] = size
    run = fly(vehicle, (target[0], target[1], target[2]), IMUS[imu_kind], seed=axis)
    y = run.att[:, axis]
    # Settles into ±0.5° within 1 s and stays there (measured: 0.3 s roll/pitch, 0.5–0.6 s yaw).
    assert settling_time(run.t, y, size, 0.5 * DEG) < 1.0
    assert np.all(np.abs(y[run.t >= 1.0] - size) < 0.5 * DEG)
    # Overshoot small (measured < 3 %), and the response really moves (90 % by 0.5 s).
    assert (y.max() - size) / size < 0.10
    assert np.any(np.abs(y[run.t <= 0.5]) >= 0.9 * size)
    # No steady error: the last 0.5 s averages to the setpoint.
    tail = y[run.t >= run.t[-1] - 0.5]
    assert abs(tail.mean() - size) < (0.1 if imu_kind == "ideal" else 0.15) * DEG
    # Other axes stay put; outputs stay in range; the vehicle never touched the ground.
    others = np.delete(run.att, axis, axis=1)
    assert np.all(np.abs(others) < 1.0 * DEG)
    assert run.pulses.min() >= 1100.0 and run.pulses.max() <= 2000.0
    assert run.plant.contact.steps == 0


def test_integral_action_removes_the_error_of_a_constant_disturbance_torque() -> None:
    m_ext = (0.01, -0.01, 0.0)  # N·m, e.g. a 2 mm CG offset: ~8 µs of command per axis
    run = fly(HORC250, (0.0, 0.0, 0.0), ImuParams.ideal(), m_ext=m_ext, duration=3.0)
    tail = run.att[run.t >= 2.5]
    assert np.all(np.abs(tail[:, :2].mean(axis=0)) < 0.1 * DEG)
    # Without the I term the same torque leaves a several-degree error (the test has teeth).
    p_only = fly(
        HORC250,
        (0.0, 0.0, 0.0),
        ImuParams.ideal(),
        m_ext=m_ext,
        duration=3.0,
        rate_i_us=(0.0, 0.0, 0.0),
    )
    assert np.all(np.abs(p_only.att[p_only.t >= 2.5, :2].mean(axis=0)) > 2.0 * DEG)


def test_link_loss_levels_descends_then_stops_motors() -> None:
    vehicle = HORC250
    run = fly(vehicle, (5 * DEG, 0.0, 0.0), ImuParams.ideal(), duration=1.0)
    ap, plant = run.ap, run.plant
    assert abs(imu_frame(plant.state)[0] - 5 * DEG) < 0.5 * DEG
    t_last = ap.status(0.0).last_seq_t
    assert t_last is not None
    t = run.t_end
    z0 = plant.state[Z]
    imu = Imu(ImuParams.ideal(), np.random.default_rng(0))
    stage1_at = stage2_at = None
    roll_at_stage2 = vz_at_stage2 = z_at_stage2 = math.nan
    while t < t_last + 2.5:
        t += DT
        pulses = ap.step(t, imu.sample(t, plant.state))
        plant.step(pulses, DT)
        if stage1_at is None and ap.failsafe is FailsafeStage.LEVEL_DESCEND:
            stage1_at = t
        if stage2_at is None and ap.failsafe is FailsafeStage.MOTORS_OFF:
            stage2_at = t
            roll_at_stage2 = float(imu_frame(plant.state)[0])
            vz_at_stage2 = float(plant.state[VZ])
            z_at_stage2 = float(plant.state[Z])
            assert pulses == (1000.0,) * 4
    assert stage1_at is not None and stage1_at - t_last == pytest.approx(0.5, abs=DT)
    assert stage2_at is not None and stage2_at - t_last == pytest.approx(2.0, abs=DT)
    assert abs(roll_at_stage2) < 0.5 * DEG  # levelled
    assert vz_at_stage2 < -0.2 and z_at_stage2 < z0 - 0.2  # descending
    assert not ap.status(t).armed
