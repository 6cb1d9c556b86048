"""`firmware-emu serve`: the world in real time, one virtual serial port per vehicle.

A thin shell around the same cores the lockstep runner uses (World, Firmware, LinkModel):
it owns the clock, the ptys (or real serial devices), the motion-capture UDP socket and the
MCAP log; it decides nothing. Each 5 ms tick:

  port bytes → uplink LinkModel → Firmware.receive (parser → autopilot) → acks ┐
  Firmware.outgoing (telemetry 10 Hz, heartbeat 1 Hz) ─────────────────────────┴→ downlink
  World.step (IMU → autopilot → pulses → plant at 1 kHz) → downlink bytes → port

Motion capture (ATT_POS_MOCAP) goes out at 100 Hz to a loopback UDP port. SIGINT/SIGTERM stop
the loop; the log is closed and the symlinks removed on the way out.

``--firmware ELF`` flies every vehicle with the flight ELF under simavr instead of the twin
(firmware_emu.hil.vehicle: one simulated chip per vehicle, each on its own thread, the port's
bytes into its radio UART); the ELF is checked before any port or log exists.
"""

from __future__ import annotations

import contextlib
import gc
import os
import signal
import socket
import sys
import time
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path

import numpy as np

from firmware_emu.autopilot.comms import Firmware, FirmwareConfig
from firmware_emu.autopilot.params import autopilot_params_for
from firmware_emu.coupling.mechanics import CouplingConfig, load_solvers
from firmware_emu.link.model import LinkModel
from firmware_emu.link.params import PRESETS
from firmware_emu.physics.dynamics import Plant
from firmware_emu.physics.imu import ImuParams
from firmware_emu.physics.vehicles import HORC250, VehicleParams
from firmware_emu.scenarios import get_scenario
from firmware_emu.serve.faulting import ServeFaults
from firmware_emu.serve.log import ServeLog
from firmware_emu.serve.loopstats import LoopStats
from firmware_emu.serve.options import (
    ServeOptions,
    check_options,
    fault_plan,
    radio_eeproms,
    radio_keys,
    restart_argv,
    vehicle_names,
)
from firmware_emu.serve.options import log_path as serve_log_path
from firmware_emu.serve.ports import Port, StopFlag
from firmware_emu.sim.coupling import world_coupling
from firmware_emu.sim.onboard import Onboard, OnboardFactory, VehicleComms
from firmware_emu.sim.world import World, WorldConfig
from groundstation.mocap.mavlink import MocapEncoder
from groundstation.protocol.messages import ResetCause
from groundstation.runtime.loop import EMULATOR_RT_PRIORITY, apply_scheduling


def coupling_for(opts: ServeOptions, names: list[str]) -> tuple[CouplingConfig | None, bool]:
    """(the world's coupling, wake on?) from the scenario or ``--couple UPPER:LOWER``."""
    spec = get_scenario(opts.scenario) if opts.scenario else None
    if spec is not None and spec.coupling is not None and opts.couple is None:
        return world_coupling(spec.coupling), spec.coupling.wake
    if opts.couple is None:
        return None, False
    parts = opts.couple.split(":")
    if len(parts) != 2 or parts[0] == parts[1] or not set(parts) <= set(names):
        raise ValueError(
            f"--couple wants UPPER:LOWER, two of {', '.join(names)}; got {opts.couple!r}"
        )
    return CouplingConfig(upper=parts[0], lower=parts[1]), True


def serve(opts: ServeOptions) -> int:
    """Run until a signal (or ``duration_s``); returns the exit status."""
    refused = check_options(opts)
    if refused:
        print(f"firmware-emu serve: {refused}", file=sys.stderr)
        return 2
    try:  # first: the log's writer thread, started below, inherits it
        scheduling = apply_scheduling(opts.scheduling, EMULATOR_RT_PRIORITY)
    except ValueError as e:
        print(f"firmware-emu: {e}", file=sys.stderr)
        return 2
    onboard: OnboardFactory | None = None
    if opts.firmware is not None:
        from firmware_emu.hil.errors import HilError
        from firmware_emu.hil.vehicle import check_elf, chip_onboard

        try:
            check_elf(opts.firmware)
            if opts.protocol != "v2" or opts.reset_cause != "power_on":
                raise HilError(
                    "--firmware flies the ELF as built: protocol v2, and its reset cause is "
                    "its own (the chip reports it)"
                )
        except HilError as e:
            print(f"firmware-emu: {e}", file=sys.stderr)
            return 2
        # a keyed vehicle's chip boots with its key record in EEPROM, as provisioned
        eeprom = radio_eeproms(opts, time.time())  # checked by check_options
        onboard = chip_onboard(opts.firmware, threaded=True, eeprom=eeprom)
    rng = np.random.default_rng(opts.seed)
    spec = get_scenario(opts.scenario) if opts.scenario else None
    faults = ServeFaults(fault_plan(opts), vehicle_names(opts), opts.duration_s)
    setups = (
        [(v.name, v.params, v.start, v.yaw) for v in spec.vehicles]
        if spec is not None
        else [(f"quad{i + 1}", HORC250, (0.0, 1.5 * i, 0.0), 0.0) for i in range(opts.vehicles)]
    )
    try:
        coupling, wake = coupling_for(opts, [n for n, *_ in setups])
    except ValueError as e:
        print(f"firmware-emu: {e}", file=sys.stderr)
        return 2
    world = World(WorldConfig(wake=wake), rng, coupling=coupling)
    if opts.devices and len(opts.devices) != len(setups):
        print(f"firmware-emu: {len(setups)} vehicles but {len(opts.devices)} --device given",
              file=sys.stderr)  # fmt: skip
        return 2
    imu = spec.imu if spec is not None else ImuParams()
    preset = PRESETS[opts.link]
    link_params = replace(preset, baud=opts.baud)
    try:
        cause = ResetCause[opts.reset_cause.upper()]
    except KeyError:
        print(f"firmware-emu: unknown reset cause {opts.reset_cause!r}", file=sys.stderr)
        return 2
    keys = radio_keys(opts)  # checked by check_options: no error left here
    fws: dict[str, VehicleComms] = {}
    ports: dict[str, Port] = {}
    up: dict[str, LinkModel] = {}
    down: dict[str, LinkModel] = {}
    mocap: dict[str, MocapEncoder] = {}
    for i, (name, params, start, yaw) in enumerate(setups):
        ap = autopilot_params_for(params, calibration_delay_s=opts.calibration_s)
        v = world.add_vehicle(name, params, start, yaw, imu, ap, onboard=onboard)
        fw_cfg = FirmwareConfig(protocol=opts.protocol, baud=opts.baud, reset_cause=cause,
                                radio_key=keys.get(name))  # fmt: skip
        fws[name] = v.onboard.comms(fw_cfg)
        faulted = faults.link(link_params, name)
        up[name] = LinkModel(faulted, rng.spawn(1)[0])
        down[name] = LinkModel(faulted, rng.spawn(1)[0])
        dev = opts.devices[i] if opts.devices else None
        ports[name] = Port(name, dev, opts.baud, opts.link_dir)
        mocap[name] = MocapEncoder(i + 1)
    first_log = opts.log or Path("logs") / time.strftime("emu-%Y%m%d-%H%M%S.mcap")
    log_path = serve_log_path(replace(opts, log=first_log), "")
    log = ServeLog(log_path, metadata={"source": "firmware-emu serve", "protocol": opts.protocol,
                                     "link": opts.link, "seed": str(opts.seed),
                                     "scheduling": scheduling,
                                     "firmware": str(opts.firmware or "twin"),
                                     "restarts": str(opts.restart_count),
                                     **faults.metadata()})  # fmt: skip
    # fw/config + fw/trace make a log re-playable through the twin, which a chip's is not
    log.record_fw_trace = opts.firmware is None
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mocap_addr = (opts.mocap_host, opts.mocap_port)
    for name, p in ports.items():
        link = f" -> {p.symlink}" if p.symlink else ""
        print(f"{name} {p.path}{link}")
    print(f"mocap udp://{opts.mocap_host}:{opts.mocap_port} (MAVLink ATT_POS_MOCAP)")
    print(f"log {log_path}")
    if scheduling != "normal":
        print(f"scheduling {scheduling}")
    for line in faults.lines():
        print(line)
    if coupling is not None:
        wake_on = "on" if wake else "off"
        print(f"coupling {coupling.upper} above {coupling.lower} (magnets, wake {wake_on})")
    for name, fw in fws.items():
        if isinstance(fw, Firmware):  # the twin's setup, for replay
            log.fw_setup(0.0, name, fw)
    restart_at: float | None = None
    boundary: dict[str, tuple[bytes, bytes]] = {}  # this tick's firmware rx/reply (fw/trace)
    print("ready", flush=True)
    _warm_up(setups[0][1], coupled=opts.couple is not None)
    gc.collect()
    gc.freeze()  # the setup's objects (numba, numpy, the world) out of the collector's way
    stop = StopFlag()
    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    dt = world.config.ll_dt
    stats = LoopStats(dt)  # per tick: its work (and flush), start to sleep, and its CPU
    overruns = 0
    t_wall0 = time.monotonic()
    log.writer.clock_origin(t_wall0)  # world time 0 (the ground station's log has its own)
    tick_start = t_wall0
    cpu_start = time.thread_time()
    k = 0
    try:
        while not stop.flag:
            t = world.t
            if opts.duration_s is not None and t >= opts.duration_s - opts.restart_offset_s:
                break
            if faults.restart_due(t):
                restart_at = t
                log.event(t, f"fault: emulator restart at {t:.3f} s")
                print(f"t={t:.3f} fault: emulator restart", flush=True)
                break
            for name, fw in fws.items():
                rx = ports[name].read()
                if rx:
                    up[name].send(t, rx)
                    log.raw(t, name, "rx", rx)
                data = up[name].receive(t)
                reply = fw.receive(t, data) + fw.outgoing(t)
                if reply:
                    down[name].send(t, reply)
                boundary[name] = (data, reply)
            world.step()
            k += 1
            if world.events:  # contacts: captures and failed attempts
                for te, text in world.events:
                    log.event(te, text)
                    print(f"t={te:.3f} {text}", flush=True)
                world.events.clear()
            for name, v in world.vehicles.items():
                log.fw_trace(t, name, *boundary[name], v.last_imu, v.pulses_us)
            for name in fws:
                tx = down[name].receive(world.t)
                if tx:
                    ports[name].write(tx)
                    log.raw(world.t, name, "tx", tx)
            if k % 2 == 0:  # 100 Hz: motion capture and the truth log
                for text in faults.events(world.t):
                    log.event(world.t, text)
                for name, v in world.vehicles.items():
                    y = v.state
                    if not faults.mocap_hidden(name, world.t):
                        pkt = mocap[name].encode(world.t, (y[0], y[1], y[2]), y[6], y[7], y[8])
                        with contextlib.suppress(OSError):
                            sock.sendto(pkt, mocap_addr)
                    log.vehicle_sample(world.t, name, v)
            if k % 20 == 0:
                for name, v in world.vehicles.items():
                    log.autopilot_status(world.t, name, v.onboard.status(world.t))
            if k % 200 == 0:
                for name, fw in fws.items():
                    log.link_stats(world.t, name, fw.counters, up[name].stats,
                                   down[name].stats, ports[name].dropped)  # fmt: skip
            # real-time pacing: world time follows the wall clock
            due = t_wall0 + k * dt
            now = time.monotonic()
            if log.tick_done(now, due - now):  # the chunk flush (0.15 s), in this tick's slack
                now = time.monotonic()
            busy_s, cpu_s = now - tick_start, time.thread_time() - cpu_start
            if now < due:
                time.sleep(due - now)
            elif now - due > 0.25:  # far behind (a stall): resynchronise, do not burst
                overruns += 1
                t_wall0 = now - k * dt
                # world time now lags the clock origin logged at the start by this much
                log.event(world.t, f"stall: world time resynchronised {now - due:.3f} s late")
            tick_start = time.monotonic()
            cpu_start = time.thread_time()
            stats.tick(busy_s, cpu_s, tick_start)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        for p in ports.values():
            p.close()
        sock.close()
        if stats.periods > 1:
            msg = stats.report(overruns)
            log.event(world.t, msg)
            print(msg, flush=True)
        log.close()
        _close_onboards(v.onboard for v in world.vehicles.values())
        print(f"stopped at t = {world.t:.2f} s; log {log_path}", flush=True)
    if restart_at is not None:
        _restart(restart_argv(opts, first_log, restart_at))
    return 0


def _restart(argv: list[str]) -> None:
    """Re-execute serve (same pid: a parent's handle stays valid): its ptys close with this
    process image, the new one makes fresh ones behind the same symlinks and boots the vehicles
    again. Normal scheduling first: importing numpy at SCHED_FIFO would trip RT throttling."""
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(sys.executable, [sys.executable, "-m", "firmware_emu", *argv])


def _close_onboards(onboards: Iterable[Onboard]) -> None:
    for ob in onboards:
        ob.close()


def _warm_up(params: VehicleParams, coupled: bool = False) -> None:
    """Load the compiled integrator (numba cache) before the clock starts: the first call
    costs 100–300 ms, which would otherwise be the loop's first, badly late, tick. A coupled
    pair also loads the contact and capture solvers now (`coupling.load_solvers`)."""
    if coupled:
        load_solvers()
    scratch = Plant(params, Plant.hover_state(params, 1.0))
    scratch.step([params.hover_pulse_us] * params.n_rotors, 0.005)
