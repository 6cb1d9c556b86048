"""A lockstep firmware scenario: its knobs (`Scenario`), what it saw (`Report`) and the
ground station's script of set points, commands and heartbeats (`_ground_script`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np


@dataclass
class Scenario:
    seed: int
    protocol: str = "v2"
    seconds: float = 8.0
    calibration_delay_s: float = 0.6
    calibration_window_s: float = 0.3
    trig: bool = False  # pass estimator-style sin/cos with the IMU samples
    direct_commands: bool = False  # v1: commands go straight to the autopilots
    corruption: float = 2e-3  # per-byte bit-flip probability on the uplink
    reset_cause: int = 0  # ResetCause both sides boot with (telemetry flags bits 3-4)


@dataclass
class Report:
    ticks: int = 0
    transitions: list[tuple[int, str, str]] = dataclasses.field(default_factory=list)
    acks: int = 0
    telemetry: int = 0
    heartbeats: int = 0
    setpoints_accepted: int = 0
    setpoints_rejected: int = 0
    max_pulse_diff_us: float = 0.0
    max_angle_diff_rad: float = 0.0
    armed_ticks: int = 0
    levels: set[str] = dataclasses.field(default_factory=set)


def _ground_script(sc: Scenario, rng: np.random.Generator, boot_us: int, end_us: int) -> list:
    """(t_us, message) pairs the ground station sends, in flight-like phases: idle set points
    (sometimes an early ARM, refused while calibrating, or with too much thrust), ARM, flight
    set points at 10-20 Hz with link losses of 0.2-3 s (both failsafe stages), CALIBRATE while
    armed (refused), DISARM or KILL, CALIBRATE while disarmed; heartbeats about once a second."""
    from groundstation.protocol.messages import Command, CommandKind, Heartbeat, Setpoint

    out: list[tuple[int, object]] = []
    seq = 0
    t = boot_us + int(rng.integers(0, 100_000))
    cal_end = boot_us + int((sc.calibration_delay_s + sc.calibration_window_s) * 1e6)

    def sp(t: int, thrust: float, tilt_deg: float = 35.0) -> None:
        nonlocal seq
        ang = rng.uniform(-1, 1, 4) * np.radians([tilt_deg, tilt_deg, 180, 180])
        if rng.random() < 0.02:
            thrust = float(rng.choice([800.0, 2300.0]))  # valid on the wire, not for the autopilot
        out.append(
            (t, Setpoint(float(ang[0]), float(ang[1]), float(ang[2]), thrust, float(ang[3]), seq))
        )
        seq = (seq + 1) & 0xFF

    def cmd(t: int, kind: int) -> None:
        out.append((t, Command(CommandKind(kind), int(rng.integers(0, 256)))))

    def period() -> int:
        return int(rng.integers(50_000, 100_000))

    next_hb = t
    while t < end_us:
        # idle phase: low thrust, maybe a premature or refused ARM
        t_idle_end = max(
            t + int(rng.integers(150_000, 400_000)), cal_end if rng.random() < 0.8 else t
        )
        while t < t_idle_end:
            sp(t, float(rng.uniform(1000, 1140)) if rng.random() < 0.9 else 1300.0, 5.0)
            if rng.random() < 0.05:
                cmd(t + 1000, 1)  # ARM
            t += period()
        cmd(t, 1)  # ARM
        # flight phase
        t_flight_end = t + int(rng.integers(800_000, 3_000_000))
        while t < t_flight_end:
            r = rng.random()
            if r < 0.04:
                t += int(rng.choice([200_000, 450_000, 700_000, 1_500_000, 2_600_000]))  # link loss
            elif r < 0.06:
                cmd(t, 3)  # CALIBRATE while armed: refused
            elif r < 0.07:
                cmd(t, 1)  # ARM again: already armed
            sp(t, float(rng.uniform(1250, 1850)))
            t += period()
        cmd(t, int(rng.choice([2, 4])))  # DISARM or KILL
        t += period()
        if rng.random() < 0.3:
            cmd(t, 3)  # CALIBRATE while disarmed: restarts the window
            t += period()
        if t >= next_hb:
            out.append((t, Heartbeat(float(t) / 1e6, 2, int(rng.integers(0, 256)))))
            next_hb = t + 1_000_000
    out.sort(key=lambda e: e[0])
    return out
