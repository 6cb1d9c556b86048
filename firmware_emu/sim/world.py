"""A world of N vehicles: plant, IMU and autopilot twin per vehicle, stepped at the LL rate.

Pure: the world owns a simulated time but reads no clock; `step()` advances it by one
low-level period. The same object is driven by the lockstep runner (`sim.py`) and, later,
by the real-time emulator shell (`serve.py`).

Coupling (`CouplingConfig`, mechanics in `world_coupling.py`): the two vehicles of the pair
carry their coupling assemblies (`coupling.with_assembly`); before contact the magnets pull
both plants, at contact a capture either succeeds (one coupled plant replaces the two) or
bounces. After coupling each vehicle's `SimVehicle.state` is its view of the coupled state
(its own CG, axes and rotors), so its IMU, the motion capture and the records see the shared
motion; both autopilots keep running, the coupled plant takes their pulses in rotor-owner order
(an active lower) or the upper's only (a passive lower, motors off). Wake (`WorldConfig.wake`):
the lower of any two vehicles loses thrust in the upper's slipstream, before and after coupling.

What flies a vehicle is its `Onboard` (the seam between the world and a flight computer): by
default `TwinOnboard`, the IMU model and the firmware twin; `add_vehicle(onboard=...)` takes a
factory for another one (firmware_emu.hil.vehicle.ChipAutopilot: the flight ELF under simavr).
Each LL period the world hands every onboard the truth and the inertial acceleration over the
last period (`SimVehicle.accel`, a finite difference of the velocity: on the ground it is 0, so
an accelerometer reads 1 g) in `ll_begin`, then collects the pulses in `ll_end`: an onboard may
run between the two (the chips of two vehicles run on their own threads).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.params import AutopilotParams, autopilot_params_for
from firmware_emu.coupling.body import with_assembly
from firmware_emu.coupling.mechanics import (
    ZERO_WRENCH,
    CaptureEvent,
    CoupledPair,
    CouplingConfig,
    attempt,
    bounce,
    check_coupling_inertia,
    couple,
    face_gap,
    magnet_wrench,
)
from firmware_emu.coupling.plant_wake import coupled_wake_factors, pair_wake_factors
from firmware_emu.physics.dynamics import N_RIGID, PSI, Plant
from firmware_emu.physics.imu import Imu, ImuParams, ImuSample
from firmware_emu.physics.vehicles import VehicleParams
from firmware_emu.sim.onboard import Onboard, OnboardFactory, TwinOnboard, twin_onboard

_NO_FORCE = np.zeros(3)  # f_ext of an unpushed plant (never written to)


def _beyond(pu: list[float], pl: list[float], reach_m: float) -> bool | None:
    """Whether |pu − pl| > reach, decided in Python floats where that is certain, else None.

    The exact test (`World._magnet_pair`) is ``sqrt(d·d) > reach`` with BLAS's d·d. Both it and
    the sum here are within 4 ulp (relative 1e-15) of the exact |d|² (three non-negative terms,
    any order, fused or not), so outside a band of ±1e-9 · reach² neither can be on the other
    side of reach²; in the band (and for a NaN) the caller does the exact test."""
    dx, dy, dz = pu[0] - pl[0], pu[1] - pl[1], pu[2] - pl[2]
    s = dx * dx + dy * dy + dz * dz
    r2 = reach_m * reach_m
    if s > r2 * (1.0 + 1e-9):
        return True
    if s < r2 * (1.0 - 1e-9):
        return False
    return None


@dataclass(frozen=True)
class WorldConfig:
    ll_rate_hz: float = 200.0  # autopilot loop [Hz]
    plant_rate_hz: float = 1000.0  # RK4 step rate [Hz]
    ground_z: float | None = 0.0  # flat ground [m]; None for free space
    wake: bool = False  # lower vehicles lose thrust in upper ones' slipstreams (wake.py)
    wake_rate_hz: float = 50.0  # wake factors refresh rate [Hz] (slipstream transit ≈ 10 ms)

    @property
    def ll_dt(self) -> float:
        return 1.0 / self.ll_rate_hz

    @property
    def plant_dt(self) -> float:
        return 1.0 / self.plant_rate_hz


@dataclass
class SimVehicle:
    """One vehicle: its truth (plant) and what flies it (its `Onboard`: sensor and firmware)."""

    name: str
    params: VehicleParams  # what flies (with the coupling assembly if it has one)
    plant: Plant  # its own plant; frozen once coupled
    onboard: Onboard
    pulses_us: tuple[float, ...]
    last_imu: ImuSample | None = None
    # inertial acceleration over the last LL period [m/s², z up]; 0 at rest on the ground
    accel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # external force on the body during [t0, t1) [N], inertial frame
    pushes: list[tuple[float, float, np.ndarray]] = field(default_factory=list)
    bare_params: VehicleParams | None = None  # without the assembly (for couple_bodies)
    coupled: CoupledPair | None = None
    _vel_prev: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), repr=False)

    @property
    def autopilot(self) -> Autopilot:
        """The firmware twin flying it (`TwinOnboard` only)."""
        if not isinstance(self.onboard, TwinOnboard):
            raise TypeError(f"{self.name} is not flown by the firmware twin")
        return self.onboard.autopilot

    @property
    def imu(self) -> Imu:
        """Its IMU model (`TwinOnboard` only)."""
        if not isinstance(self.onboard, TwinOnboard):
            raise TypeError(f"{self.name} is not flown by the firmware twin")
        return self.onboard.imu

    @property
    def state(self) -> np.ndarray:
        """Own 12 + rotors state: the plant's, or the member view of the coupled plant."""
        if self.coupled is None:
            return self.plant.state
        return self.coupled.member_state(self.name)

    @property
    def body_plant(self) -> Plant:
        """The plant that integrates this vehicle now."""
        return self.plant if self.coupled is None else self.coupled.plant

    def push_force(self, t: float) -> np.ndarray:
        """The external force at ``t`` [N]: a new array (callers add to it)."""
        f = np.zeros(3)
        for t0, t1, force in self.pushes:
            if t0 <= t < t1:
                f += force
        return f


class World:
    """N vehicles; at most one pair of them may couple (`coupling`)."""

    def __init__(
        self,
        config: WorldConfig | None = None,
        rng: np.random.Generator | None = None,
        coupling: CouplingConfig | None = None,
    ):
        self.config = config or WorldConfig()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.coupling = coupling
        self.t = 0.0
        self.vehicles: dict[str, SimVehicle] = {}
        self.pair: CoupledPair | None = None
        self.captures: list[CaptureEvent] = []  # every contact, successful or not
        self.events: list[tuple[float, str]] = []  # drained by the runner
        self._k = 0
        self._in_contact = False
        ratio = self.config.plant_rate_hz / self.config.ll_rate_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError("plant rate must be an integer multiple of the LL rate")
        self._sub = round(ratio)
        self._ll_dt = self.config.ll_dt
        self._wake_every = max(1, round(self.config.ll_rate_hz / self.config.wake_rate_hz))

    def flight_params(self, name: str, params: VehicleParams) -> VehicleParams:
        """What ``name`` flies with: ``params`` plus its assembly if it is in the coupling pair."""
        c = self.coupling
        if c is None or name not in (c.upper, c.lower):
            return params
        return with_assembly(params, c.assembly, c.offset_m, c.vehicle_height_m)

    def add_vehicle(
        self,
        name: str,
        params: VehicleParams,
        position: tuple[float, float, float] = (0.0, 0.0, 0.0),
        yaw: float = 0.0,
        imu_params: ImuParams | None = None,
        autopilot_params: AutopilotParams | None = None,
        onboard: OnboardFactory | None = None,
    ) -> SimVehicle:
        """Place a vehicle at rest (motors stopped); its IMU and autopilot boot now.
        ``onboard``: what flies it (default the twin, `twin_onboard`)."""
        if name in self.vehicles:
            raise ValueError(f"vehicle {name!r} already exists")
        fly = self.flight_params(name, params)
        y0 = np.zeros(N_RIGID + fly.n_rotors)
        y0[:3] = position
        y0[PSI] = yaw
        plant = Plant(fly, y0, dt=self.config.plant_dt, ground_z=self.config.ground_z)
        plant.t = self.t
        imu = Imu(imu_params or ImuParams(), self.rng, t_boot=self.t)
        ap_params = autopilot_params or autopilot_params_for(params)
        ob = (onboard or twin_onboard)(name, imu, ap_params, self.t)
        off = ap_params.pulse_off_us
        v = SimVehicle(name, fly, plant, ob, tuple([off] * fly.n_rotors), bare_params=params)
        self.vehicles[name] = v
        c = self.coupling
        if (
            c is not None
            and name in (c.upper, c.lower)
            and {c.upper, c.lower} <= set(self.vehicles)
        ):
            up, lo = self.vehicles[c.upper].bare_params, self.vehicles[c.lower].bare_params
            assert up is not None and lo is not None
            check_coupling_inertia(c, up, lo)  # fail before flight, not at capture
        return v

    def push(self, name: str, t0: float, duration: float, force_n: np.ndarray) -> None:
        """Apply an external force [N, inertial] to a vehicle during [t0, t0 + duration)."""
        self.vehicles[name].pushes.append((t0, t0 + duration, np.asarray(force_n, dtype=float)))

    def contact_steps(self, name: str) -> int:
        """Ground-contact steps of the plant(s) that carried ``name``."""
        v = self.vehicles[name]
        extra = 0 if v.coupled is None else v.coupled.plant.contact.steps
        return v.plant.contact.steps + extra

    # -- stepping ------------------------------------------------------------------------
    def step(self) -> None:
        """One low-level period: IMU → autopilot → pulses (ZOH) → plant(s), every vehicle."""
        dt = self._ll_dt
        t = self.t
        for v in self.vehicles.values():
            v.onboard.ll_begin(t, dt, v.state, v.accel)
        for v in self.vehicles.values():
            v.pulses_us = tuple(v.onboard.ll_end())
            v.last_imu = v.onboard.last_imu
        if self.config.wake and self._k % self._wake_every == 0:
            self._update_wake()
        pair_names = self._magnet_pair()
        for v in self.vehicles.values():
            if v.coupled is None and v.name not in pair_names:
                # no push: the plant reads, never writes, f_ext; one zero array serves
                v.plant.f_ext = v.push_force(t) if v.pushes else _NO_FORCE
                v.plant.step(v.pulses_us, dt)
        if self.pair is not None:
            self._step_coupled(t, dt)
        elif pair_names:
            self._step_magnet_pair(t)
        for v in self.vehicles.values():  # the acceleration the next period's sensors feel
            # in Python floats: the same IEEE operations as on the arrays, at half the cost
            vx, vy, vz = v.state[3:6].tolist()
            px, py, pz = v._vel_prev
            v.accel = np.array(((vx - px) / dt, (vy - py) / dt, (vz - pz) / dt))
            v._vel_prev = (vx, vy, vz)
        self.t = t + dt
        self._k += 1

    def _magnet_pair(self) -> tuple[str, ...]:
        """The pair, if its faces are close enough for the magnets (stepped at the plant rate)."""
        c = self.coupling
        if c is None or self.pair is not None:
            return ()
        yu, yl = self.vehicles[c.upper].plant.state, self.vehicles[c.lower].plant.state
        reach = c.offset_m + 2.0 * c.assembly.range_m + 0.05
        far = _beyond(yu[0:3].tolist(), yl[0:3].tolist(), reach)
        if far is None:  # too close to the reach to tell: |d| as np.linalg.norm computes it
            d = yu[0:3] - yl[0:3]
            far = math.sqrt(d.dot(d)) > reach
        return () if far else (c.upper, c.lower)

    def _step_coupled(self, t: float, dt: float) -> None:
        pair = self.pair
        assert pair is not None
        u, lo = self.vehicles[pair.config.upper], self.vehicles[pair.config.lower]
        # unpushed: zeros + zeros is zeros (+0.0), the shared read-only zero array
        pair.plant.f_ext = (
            u.push_force(t) + lo.push_force(t) if u.pushes or lo.pushes else _NO_FORCE
        )
        pair.plant.step(pair.pulses(u.pulses_us, lo.pulses_us), dt)

    def _step_magnet_pair(self, t: float) -> None:
        c = self.coupling
        assert c is not None
        u, lo = self.vehicles[c.upper], self.vehicles[c.lower]
        pdt = self.config.plant_dt
        for i in range(self._sub):
            ts = t + i * pdt
            if self.pair is not None:
                self._step_coupled(ts, pdt)
                continue
            w = magnet_wrench(c, u.plant.state, lo.plant.state) if c.magnet else ZERO_WRENCH
            u.plant.f_ext, u.plant.m_ext = u.push_force(ts) + w.f_upper, w.m_upper
            lo.plant.f_ext, lo.plant.m_ext = lo.push_force(ts) + w.f_lower, w.m_lower
            u.plant.step(u.pulses_us, pdt)
            lo.plant.step(lo.pulses_us, pdt)
            self._check_contact(ts + pdt)
        u.plant.m_ext = np.zeros(3)
        lo.plant.m_ext = np.zeros(3)

    def _check_contact(self, t: float) -> None:
        c = self.coupling
        assert c is not None
        u, lo = self.vehicles[c.upper], self.vehicles[c.lower]
        gap, miss = face_gap(c, u.plant.state, lo.plant.state)
        touching = gap <= 0.0 and miss <= c.contact_radius_m
        if not touching:
            if gap > 1e-3 or miss > c.contact_radius_m:
                self._in_contact = False
            return
        if self._in_contact:  # still resting on the face after a failed attempt
            bounce(c, u.plant, lo.plant, gap)
            return
        self._in_contact = True
        assert u.bare_params is not None and lo.bare_params is not None
        ev = attempt(c, u.bare_params, lo.bare_params, u.plant.state, lo.plant.state, gap, t)
        self.captures.append(ev)
        r = ev.result
        detail = (
            f"miss {1e3 * r.miss_m:.1f} mm, closing {r.closing_speed_m_s:.2f} m/s, "
            f"tilt {np.degrees(r.tilt_rad):.1f} deg"
        )
        if r.success:
            self.pair = couple(
                c, r, u.plant.state, lo.plant.state, t, self.config.plant_dt, self.config.ground_z
            )
            u.coupled = lo.coupled = self.pair
            mode = "active" if c.lower_active else "passive"
            self.events.append((t, f"capture: {c.upper} coupled to {c.lower} ({mode}; {detail})"))
        else:
            bounce(c, u.plant, lo.plant, gap)
            self.events.append((t, f"capture failed: {r.message} ({detail})"))

    def _update_wake(self) -> None:
        if self.pair is not None:
            self.pair.plant.thrust_factor = coupled_wake_factors(self.pair)
        free = [v for v in self.vehicles.values() if v.coupled is None]
        for lo in free:
            eta = np.ones(lo.params.n_rotors)
            for up in free:
                if up is not lo:
                    f = pair_wake_factors(up.plant, lo.plant)
                    if f is not None:
                        eta *= np.asarray(f)
            lo.plant.thrust_factor = eta
