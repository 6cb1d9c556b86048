"""Lockstep runner: World + ground-station ticks + each vehicle's wire and radio, in one process.

Deterministic and seeded (one `numpy.random.Generator` for everything), faster than real
time. Timeline of a run: t = 0 boot (vehicles at rest on the ground, IMUs settling, LEDs on),
the ground station streams idle set points; once an autopilot finishes its IMU calibration
the station arms it; when every vehicle is armed the flight starts (flight time τ = 0) and
the scenario's way points, pushes and evaluation are in flight time.

Rates: HL 20 Hz (scenario), LL 200 Hz, plant 1 kHz, log 100 Hz, autopilot status 10 Hz.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from firmware_emu.autopilot.comms import Firmware
from firmware_emu.autopilot.types import AutopilotMode
from firmware_emu.link.setup import LinkSetup
from firmware_emu.physics.dynamics import PSI
from firmware_emu.physics.vehicles import VehicleParams
from firmware_emu.scenarios.base import Recording, ScenarioResult, ScenarioSpec, VehicleRecord
from firmware_emu.sim.coupling import coupling_plan, station_config, world_coupling
from firmware_emu.sim.dropout import MocapWatch
from firmware_emu.sim.link import LockstepLink
from firmware_emu.sim.log import SimLog
from firmware_emu.sim.onboard import Onboard, OnboardFactory, TwinOnboard
from firmware_emu.sim.overrides import autopilot_params_with
from firmware_emu.sim.world import World, WorldConfig
from groundstation.control.highlevel import HLParams
from groundstation.control.limits import Limits
from groundstation.control.pd import PDGains
from groundstation.control.thrust_map import ThrustMap
from groundstation.mocap.frame import MocapFrame
from groundstation.protocol.messages import Command, CommandAck, CommandKind
from groundstation.scenarios.runner import after_coupling
from groundstation.station.fleet import Fleet
from groundstation.station.vehicle import VehicleStation

ARM_TIMEOUT_S = 20.0  # after the calibration delay, give up arming [s]
LIFTOFF_Z_M = 0.1  # above the ground by this, a vehicle is airborne; contacts count from then


@dataclass(frozen=True)
class SimConfig:
    seed: int = 0
    ll_rate_hz: float = 200.0
    plant_rate_hz: float = 1000.0
    log_rate_hz: float = 100.0
    status_rate_hz: float = 10.0
    mocap_sigma_m: float = 0.001  # Vicon position noise [m]
    mocap_yaw_sigma_rad: float = 0.002
    flight_s: float | None = None  # override the scenario's flight duration
    # onboard autopilot fields replaced on every vehicle (`firmware-emu sim --fw`); checked by
    # `check_fw_overrides`
    fw_overrides: Mapping[str, Any] = field(default_factory=dict)
    # per vehicle, its link instead of the scenario's (`firmware_emu.faults`: a :VEHICLE fault)
    links: Mapping[str, LinkSetup] = field(default_factory=dict)
    # (vehicle, t) → whether motion capture misses that body now (a mocap dropout); the frame's
    # noise is still drawn, so the random streams stay those of a run without the dropout
    mocap_hidden: Callable[[str, float], bool] | None = None


def _mode(onboard: Onboard, t: float) -> AutopilotMode:
    """The onboard's mode at ``t``: the twin's own attribute (what its `Autopilot.status` would
    report, without building the status every tick of the calibration), or a chip's status."""
    if type(onboard) is TwinOnboard:
        return onboard.autopilot.mode
    return onboard.status(t).mode


def hl_params_for(vehicle: VehicleParams, gains: PDGains) -> HLParams:
    """The ground station's controller data for a vehicle: its mass and a hover-tuned map."""
    tmap = ThrustMap.tuned_for_hover(
        vehicle.mass_kg,
        vehicle.hover_pulse_us,
        pulse_min_us=vehicle.motor.pulse_min_us,
        pulse_max_us=vehicle.motor.pulse_max_us,
    )
    return HLParams(gains=gains, mass_kg=vehicle.mass_kg, thrust_map=tmap, limits=Limits())


@dataclass
class SimRun:
    spec: ScenarioSpec
    config: SimConfig
    recording: Recording
    result: ScenarioResult
    sim_seconds: float
    outputs: dict[str, Path] = field(default_factory=dict)


def run_scenario(
    spec: ScenarioSpec,
    config: SimConfig | None = None,
    log: SimLog | None = None,
    progress: Callable[[float, float], None] | None = None,
    onboard: OnboardFactory | None = None,
) -> SimRun:
    """Fly a scenario in lockstep and evaluate it. ``log`` receives every record. ``onboard``
    builds what flies each vehicle (default the firmware twin; `hil.vehicle.chip_onboard` for
    the flight ELF under simavr); the run closes what it built."""
    worlds: list[World] = []
    try:
        return _fly(spec, config, log, progress, onboard, worlds)
    finally:
        for w in worlds:
            for v in w.vehicles.values():
                v.onboard.close()


def _fly(
    spec: ScenarioSpec,
    config: SimConfig | None,
    log: SimLog | None,
    progress: Callable[[float, float], None] | None,
    onboard: OnboardFactory | None,
    worlds: list[World],
) -> SimRun:
    cfg = config or SimConfig()
    rng = np.random.default_rng(cfg.seed)
    flight_s = cfg.flight_s if cfg.flight_s is not None else spec.flight_s
    cs = spec.coupling
    world = World(
        WorldConfig(cfg.ll_rate_hz, cfg.plant_rate_hz, wake=cs is not None and cs.wake),
        rng,
        coupling=None if cs is None else world_coupling(cs),
    )
    worlds.append(world)
    stations: dict[str, VehicleStation] = {}
    links: dict[str, LockstepLink] = {}
    rec = Recording()
    for vs in spec.vehicles:
        overrides: dict[str, Any] = (
            {} if spec.calibration_s is None else {"calibration_delay_s": spec.calibration_s}
        )
        overrides.update(cfg.fw_overrides)  # --fw wins over the scenario's calibration delay
        ap_params = autopilot_params_with(vs.params, overrides)
        v = world.add_vehicle(
            vs.name, vs.params, vs.start, vs.yaw, spec.imu, ap_params, onboard=onboard
        )
        st_cfg = None
        if cs is not None and vs.name in (cs.upper, cs.lower):
            st_cfg = station_config(cs, v.params)
        stations[vs.name] = VehicleStation(
            vs.name, hl_params_for(v.params, vs.gains or spec.gains), st_cfg
        )
        link_setup = cfg.links.get(vs.name, spec.link)
        links[vs.name] = LockstepLink(v.onboard, link_setup, rng.spawn(1)[0])
        rec.vehicles[vs.name] = VehicleRecord()
    gs = Fleet(stations)
    if log is not None:  # how each firmware twin was built (fw/config, for replay)
        for name, link in links.items():
            if isinstance(link.firmware, Firmware):
                log.fw_setup(0.0, name, link.firmware)
    plan = None
    if cs is not None:
        bare = {vs.name: vs.params for vs in spec.vehicles}
        plan = coupling_plan(cs, bare[cs.upper], bare[cs.lower])
    after = [] if cs is None else sorted(cs.after, key=lambda a: a.delay_s)
    hl_every = max(1, round(cfg.ll_rate_hz / spec.hl_rate_hz))
    log_every = max(1, round(cfg.ll_rate_hz / cfg.log_rate_hz))
    status_every = max(1, round(cfg.ll_rate_hz / cfg.status_rate_hz))
    cal_delay = max(v.onboard.calibration_delay_s for v in world.vehicles.values())
    waypoints = sorted(spec.waypoints, key=lambda w: w.t)
    wp_next = 0
    arm_sent: set[str] = set()
    armed: set[str] = set()
    t_flight: float | None = None
    expected_total = cal_delay + 2.0 + flight_s

    def event(t: float, msg: str) -> None:
        rec.events.append((t, msg))
        if log is not None:
            log.event(t, msg)

    watch = MocapWatch()  # motion capture's dropouts: the live station's hold-then-land
    k = 0
    while True:
        t = world.t
        tau = t - t_flight if t_flight is not None else -math.inf
        if t_flight is None and t > cal_delay + ARM_TIMEOUT_S:
            event(t, "arming timed out; flight never started")
            break
        if t_flight is not None and tau >= flight_s - 1e-9:
            break
        # -- high level: mocap → ground station → links ----------------------------------
        if k % hl_every == 0:
            while wp_next < len(waypoints) and t_flight is not None and waypoints[wp_next].t <= tau:
                w = waypoints[wp_next]
                gs.goto(t, w.vehicle, w.position, w.yaw, w.velocity)
                wp_next += 1
            if plan is not None and cs is not None and t_flight is not None:
                if cs.start_t <= tau and plan.upper not in gs.plans:
                    gs.start_intercept(t, plan)
                t_c = gs.coupled_at.get(plan.upper)
                while after and t_c is not None and t >= t_c + after[0].delay_s:
                    after_coupling(gs, plan.upper, after.pop(0), t)
            frames = {}
            for name in stations:
                y = world.vehicles[name].state
                noise = rng.normal(0.0, cfg.mocap_sigma_m, 3)
                yaw_noise = rng.normal(0.0, cfg.mocap_yaw_sigma_rad)
                if cfg.mocap_hidden is not None and cfg.mocap_hidden(name, t):
                    continue  # unseen: Fleet.tick takes a missing frame as a dropout
                frames[name] = MocapFrame(
                    t,
                    (float(y[0] + noise[0]), float(y[1] + noise[1]), float(y[2] + noise[2])),
                    float(y[PSI] + yaw_noise),
                )
                watch.seen(name, t)
            ticks = gs.tick(t, frames)
            if plan is not None and math.isnan(rec.coupling_detected_t):
                rec.coupling_detected_t = gs.coupled_at.get(plan.upper, math.nan)
            for name, tick in ticks.items():
                for e in tick.events:
                    event(t, e)
                for c in tick.commands:
                    links[name].send(t, c)
                # a body motion capture stops seeing: hold, then land with the set points
                # stopped, as the live station does (sim/dropout.py)
                sent, dropout_events = watch.apply(t, gs, name, tick.mode)
                for e in dropout_events:
                    event(t, e)
                if sent:
                    links[name].send(t, tick.setpoint)
                vr = rec.vehicles[name]
                sat = tick.hl is not None and tick.hl.saturation.any
                vr.hl_t.append(tau)
                vr.hl_saturated.append(bool(sat))
                if log is not None:
                    log.hl_tick(t, name, frames.get(name), tick, sent=sent)
        # -- links: bytes through the radio model into each firmware twin's parser ---------
        for name, link in links.items():
            for msg in link.tick(t):
                if isinstance(msg, CommandAck):
                    event(
                        t,
                        f"{name}: {msg.kind.name} {'accepted' if msg.accepted else 'refused'}"
                        + (f" ({msg.reason})" if msg.reason else ""),
                    )
                    if msg.accepted and msg.kind is CommandKind.ARM:
                        armed.add(name)
        # -- preflight: arm each vehicle once its calibration is done -------------------
        if t_flight is None:
            for name, v in world.vehicles.items():
                if name not in arm_sent and _mode(v.onboard, t) is AutopilotMode.DISARMED:
                    arm_sent.add(name)
                    event(t, f"{name}: calibration done, arming")
                    links[name].send(t, Command(CommandKind.ARM))
            if len(armed) == len(world.vehicles):
                t_flight = t + 0.5
                rec.t_flight_start = t_flight
                event(t, f"all vehicles armed; flight starts at t = {t_flight:.3f} s")
                for p in spec.pushes:
                    world.push(p.vehicle, t_flight + p.t, p.duration_s, np.array(p.force_n))
                    rec.events.append((t_flight + p.t, f"{p.vehicle}: push {p.force_n} N"))
        # -- low level and physics ------------------------------------------------------
        world.step()
        if log is not None:  # the firmware boundary of this tick (fw/trace, for replay)
            for name, link in links.items():
                v = world.vehicles[name]
                log.fw_trace(t, name, link.last_rx, link.last_reply, v.last_imu, v.pulses_us)
        if world.events:  # contacts: captures and failed attempts
            for te, text in world.events:
                event(te, text)
            world.events.clear()
            rec.captures = list(world.captures)
        k += 1
        if k % log_every == 0:
            tt = world.t
            tau_now = tt - t_flight if t_flight is not None else tt - math.inf
            for name, v in world.vehicles.items():
                vr = rec.vehicles[name]
                if t_flight is not None:
                    if not vr.airborne and v.state[2] > LIFTOFF_Z_M + v.plant.ground_z_or_zero:
                        vr.airborne = True
                        vr.contact_steps_at_takeoff = world.contact_steps(name)
                    vr.t.append(tau_now)
                    vr.state.append(v.state[:12].copy())
                    vr.pos_sp.append(stations[name].reference_pos.copy())
                    vr.pulses_us.append(v.pulses_us)
                if log is not None:
                    log.vehicle_sample(tt, name, v)
        if log is not None and k % status_every == 0:
            for name, v in world.vehicles.items():
                log.autopilot_status(world.t, name, v.onboard.status(world.t))
        if progress is not None and k % round(cfg.ll_rate_hz) == 0:
            progress(world.t, expected_total)
    for name, v in world.vehicles.items():
        vr = rec.vehicles[name]
        steps = world.contact_steps(name)
        vr.contact_steps_end = steps if vr.airborne else vr.contact_steps_at_takeoff
        rec.vehicles[name].max_impact_speed_m_s = max(
            v.plant.contact.max_impact_speed_m_s, v.body_plant.contact.max_impact_speed_m_s
        )
    if t_flight is None:
        result = ScenarioResult(spec.name, cfg.seed, False, (), {"flight_started": 0.0})
    else:
        crit, metrics = spec.evaluate(rec, spec)
        metrics["flight_start_s"] = t_flight
        result = ScenarioResult(spec.name, cfg.seed, all(c.ok for c in crit), tuple(crit), metrics)
    if log is not None:
        log.result(world.t, result)
    return SimRun(spec, cfg, rec, result, world.t)
