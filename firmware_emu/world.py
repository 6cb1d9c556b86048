"""A world of N vehicles: plant, IMU and autopilot twin per vehicle, stepped at the LL rate.

Pure: the world owns a simulated time but reads no clock; `step()` advances it by one
low-level period. The same object is driven by the lockstep runner (`sim.py`) and, later,
by the real-time emulator shell (`serve.py`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from firmware_emu.autopilot import Autopilot, AutopilotParams, autopilot_params_for
from firmware_emu.dynamics import N_RIGID, PSI, Plant
from firmware_emu.imu import Imu, ImuParams, ImuSample
from firmware_emu.vehicles import VehicleParams


@dataclass(frozen=True)
class WorldConfig:
    ll_rate_hz: float = 200.0  # autopilot loop [Hz]
    plant_rate_hz: float = 1000.0  # RK4 step rate [Hz]
    ground_z: float | None = 0.0  # flat ground [m]; None for free space

    @property
    def ll_dt(self) -> float:
        return 1.0 / self.ll_rate_hz

    @property
    def plant_dt(self) -> float:
        return 1.0 / self.plant_rate_hz


@dataclass
class SimVehicle:
    """One vehicle: its truth (plant), its sensor and its firmware twin."""

    name: str
    params: VehicleParams
    plant: Plant
    imu: Imu
    autopilot: Autopilot
    pulses_us: tuple[float, ...]
    last_imu: ImuSample | None = None
    # external force on the body during [t0, t1) [N], inertial frame
    pushes: list[tuple[float, float, np.ndarray]] = field(default_factory=list)

    @property
    def state(self) -> np.ndarray:
        return self.plant.state


class World:
    """N independent vehicles (coupling arrives with the coupling issue)."""

    def __init__(self, config: WorldConfig | None = None, rng: np.random.Generator | None = None):
        self.config = config or WorldConfig()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.t = 0.0
        self.vehicles: dict[str, SimVehicle] = {}
        ratio = self.config.plant_rate_hz / self.config.ll_rate_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError("plant rate must be an integer multiple of the LL rate")

    def add_vehicle(
        self,
        name: str,
        params: VehicleParams,
        position: tuple[float, float, float] = (0.0, 0.0, 0.0),
        yaw: float = 0.0,
        imu_params: ImuParams | None = None,
        autopilot_params: AutopilotParams | None = None,
    ) -> SimVehicle:
        """Place a vehicle at rest (motors stopped); its IMU and autopilot boot now."""
        if name in self.vehicles:
            raise ValueError(f"vehicle {name!r} already exists")
        y0 = np.zeros(N_RIGID + params.n_rotors)
        y0[:3] = position
        y0[PSI] = yaw
        plant = Plant(params, y0, dt=self.config.plant_dt, ground_z=self.config.ground_z)
        plant.t = self.t
        imu = Imu(imu_params or ImuParams(), self.rng, t_boot=self.t)
        ap = Autopilot(autopilot_params or autopilot_params_for(params), t_boot=self.t)
        off = ap.params.pulse_off_us
        v = SimVehicle(name, params, plant, imu, ap, tuple([off] * params.n_rotors))
        self.vehicles[name] = v
        return v

    def push(self, name: str, t0: float, duration: float, force_n: np.ndarray) -> None:
        """Apply an external force [N, inertial] to a vehicle during [t0, t0 + duration)."""
        self.vehicles[name].pushes.append((t0, t0 + duration, np.asarray(force_n, dtype=float)))

    def step(self) -> None:
        """One low-level period: IMU → autopilot → pulses (ZOH) → plant, for every vehicle."""
        dt = self.config.ll_dt
        t = self.t
        for v in self.vehicles.values():
            sample = v.imu.sample(t, v.plant.state)
            v.last_imu = sample
            v.pulses_us = v.autopilot.step(t, sample)
            f = np.zeros(3)
            for t0, t1, force in v.pushes:
                if t0 <= t < t1:
                    f += force
            v.plant.f_ext = f
            v.plant.step(v.pulses_us, dt)
        self.t = t + dt
