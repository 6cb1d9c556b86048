"""`groundstation --emulate …` / `--port …`: check the whole command line, then fly.

`plan` checks every option, port, file and fault of a flight and returns a `FlightPlan`, or
raises `UsageError`; nothing is started or written before it returns (no emulator process, no
log file). `fly` then starts the emulator (with --emulate), the runtime and the TUI or the
flight script.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from groundstation.cli.checks import (
    check_mocap_url,
    check_new_file,
    check_number,
    check_port,
    mocap_ids,
    pairs,
    protocols,
)
from groundstation.cli.errors import UsageError

# Options that only mean something with --emulate, and their defaults (None in the parser, so
# that one given with --port is seen and refused rather than silently ignored).
EMULATE_DEFAULTS: dict[str, Any] = {
    "vehicles": 2,
    "calibration_s": 5.0,
    "link": "node-to-node",
    "seed": 0,
}


@dataclass
class FlightPlan:
    """A checked command line: what `fly` starts."""

    names: list[str]
    protos: dict[str, str]
    ports: dict[str, str]  # hardware (--port); with --emulate the emulator's, once it runs
    log: Path
    settings: Any  # RuntimeSettings
    pair: Any = None  # PairConfig
    script: Any = None  # headless Script
    ids: dict[int, str] = field(default_factory=dict)
    bodies: dict[str, str] = field(default_factory=dict)
    emulator: Any = None  # EmulatorOptions with --emulate
    mocap: str | None = None
    faults: dict[str, list[str]] = field(default_factory=dict)  # per vehicle, described
    radio_keys: dict[str, str] = field(default_factory=dict)  # vehicle → key file (--radio-key)


def plan(args: argparse.Namespace) -> FlightPlan:
    """Every check of a flight's command line; `UsageError` before anything starts."""
    from groundstation.runtime.settings import RuntimeSettings
    from groundstation.station.validation import Geofence

    if not args.emulate and not args.port:
        raise UsageError("give --emulate, or --port NAME=URL for each vehicle (see --help)")
    if args.emulate and args.port:
        raise UsageError("--emulate and --port exclude each other")
    if not args.emulate:
        if args.fault:
            raise UsageError("--fault needs --emulate (the emulator applies the faults)")
        for dest in (*EMULATE_DEFAULTS, "firmware"):
            if getattr(args, dest) is not None:
                opt = "--" + dest.replace("_", "-")
                raise UsageError(f"{opt} needs --emulate (it is an option of the emulator)")
    else:
        if args.mocap is not None:
            raise UsageError("--mocap is for hardware: --emulate brings its own motion capture")
        for dest, default in EMULATE_DEFAULTS.items():
            if getattr(args, dest) is None:
                setattr(args, dest, default)
    check_number(args.rate, "--rate [Hz]", 1.0, 200.0)
    if args.baud <= 0:
        raise UsageError(f"--baud must be a positive bit rate (e.g. 19200), got {args.baud}")
    script = None
    if args.headless:
        from groundstation.headless.errors import ScriptError
        from groundstation.headless.script import load_script

        try:
            script = load_script(args.headless)
        except (OSError, ScriptError) as e:
            raise UsageError(f"flight script: {e}") from None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    log = Path(args.log) if args.log else Path("logs") / f"gs-{stamp}.mcap"
    check_new_file(log, "--log")
    pair = None
    if args.pair:
        from groundstation.scenarios.errors import PairError
        from groundstation.scenarios.pair import PairConfig, PairData

        try:
            pair = PairConfig.parse(args.pair, PairData.load(args.pair_data))
        except PairError as e:
            raise UsageError(str(e)) from None
    elif args.pair_data:
        raise UsageError("--pair-data needs --pair UPPER:LOWER (which two vehicles carry it)")
    emulator = None
    if args.emulate:
        emulator = _emulator_options(args, log, pair)
        names = [f"quad{i + 1}" for i in range(args.vehicles)]
        ports: dict[str, str] = {}
    else:
        ports = pairs(args.port, "--port")
        names = list(ports)
        for n, url in ports.items():
            check_port(n, url)
        if pair is not None and not {pair.upper, pair.lower} <= set(names):
            raise UsageError(f"--pair {args.pair}: no --port for {pair.upper} or {pair.lower}")
        if args.mocap is not None:
            check_mocap_url(args.mocap)
    protos = protocols(args.protocol, names)
    if emulator is not None:
        if len(set(protos.values())) > 1:
            raise UsageError("the emulator serves one protocol for every vehicle")
        emulator.protocol = protos[names[0]]
    ids, bodies = mocap_ids(args.mocap_id, names)
    from groundstation.mavlink.settings import bridge_settings

    # loopback only unless --mavlink-remote; --mavlink-key: signing required (a ValueError:
    # a usage error, saying what to change)
    bridge = bridge_settings(args.mavlink, args.mavlink_key, allow_remote=args.mavlink_remote)
    for warning in bridge.warnings:
        print(f"groundstation: WARNING: {warning}", file=sys.stderr)
    if script is not None:
        unknown = script.vehicles() - set(names)
        if unknown:
            raise UsageError(f"the script names unknown vehicles: {', '.join(sorted(unknown))}")
    try:
        settings = RuntimeSettings(
            rate_hz=args.rate,
            baud=args.baud,
            geofence=Geofence.parse(args.geofence) if args.geofence else Geofence(),
            scheduling=args.scheduling,
            mavlink=bridge,
        )
    except ValueError as e:
        raise UsageError(f"{e} (see --help)") from None
    keys = _radio_keys(args.radio_key, names, protos)
    if emulator is not None:
        emulator.radio_keys = dict(keys)
    faults: dict[str, list[str]] = {}
    if emulator is not None and (emulator.faults or emulator.firmware is not None or keys):
        faults = _check_emulator(emulator)
    return FlightPlan(names, protos, ports, log, settings, pair, script, ids, bodies, emulator,
                      None if emulator is not None else args.mocap, faults, keys)  # fmt: skip


def _radio_keys(specs: list[str], names: list[str], protos: dict[str, str]) -> dict[str, str]:
    """``--radio-key NAME=KEYFILE`` → vehicle → key file, each file loaded once here (missing,
    loose permissions, malformed: refused now, with the file's own reason)."""
    from groundstation.keys import KeyFileError, key_path, vehicle_keys

    try:
        vehicle_keys(specs, names)
    except KeyFileError as e:
        raise UsageError(str(e)) from None
    out = {}
    for spec in specs:
        name, _, path = spec.partition("=")
        if protos[name] != "v2":
            raise UsageError(f"--radio-key {name}: authenticated frames need protocol v2")
        out[name] = str(key_path(path))
    return out


def _check_emulator(o: Any) -> dict[str, list[str]]:
    """The emulator checks its options, `--fault`s and `--firmware` ELF (`serve --check`, a
    subprocess: the ground station never imports firmware_emu) and starts nothing."""
    from groundstation.runtime.emulator import Emulator
    from groundstation.runtime.errors import EmulatorError

    probe = Emulator(replace(o))  # a copy: it fills in its own link folder and mocap port
    try:
        return probe.check()
    except EmulatorError as e:
        raise UsageError(str(e)) from None
    finally:
        probe.close()


def _emulator_options(args: argparse.Namespace, log: Path, pair: Any) -> Any:
    from groundstation.runtime.emulator import EmulatorOptions

    if args.vehicles < 1:
        raise UsageError(f"--vehicles must be 1 or more, got {args.vehicles}")
    check_number(args.calibration_s, "--calibration-s", 0.0)
    if args.seed < 0:
        raise UsageError(f"--seed must be 0 or more, got {args.seed}")
    names = [f"quad{i + 1}" for i in range(args.vehicles)]
    if pair is not None and not {pair.upper, pair.lower} <= set(names):
        raise UsageError(f"--pair {args.pair}: the emulator's vehicles are {', '.join(names)}")
    firmware = Path(args.firmware) if args.firmware else None
    if firmware is not None and not firmware.is_file():
        raise UsageError(f"--firmware {firmware}: no such file (build it: make firmware)")
    emu_log = log.with_name(log.stem + "-emu.mcap")
    check_new_file(emu_log, "the emulator's log")
    return EmulatorOptions(
        vehicles=args.vehicles,
        calibration_s=args.calibration_s,
        link=args.link,
        log=emu_log,
        seed=args.seed,
        couple=None if pair is None else f"{pair.upper}:{pair.lower}",
        firmware=firmware,
        baud=args.baud,
        faults=list(args.fault),
    )


def fly(args: argparse.Namespace) -> int:
    """Check (`plan`), then start the emulator, the runtime and the TUI or the script."""
    from groundstation.runtime.emulator import Emulator
    from groundstation.runtime.errors import EmulatorError
    from groundstation.runtime.process import RuntimeProcess
    from groundstation.runtime.shell import RuntimeOptions
    from groundstation.runtime.vehicle import VehiclePort
    from groundstation.station.config import VehicleConfig, default_vehicles

    p = plan(args)
    emulator: Emulator | None = None
    ports, mocap = p.ports, p.mocap
    if p.emulator is not None:
        o = p.emulator
        emulator = Emulator(o)
        print(f"starting firmware-emu serve: {o.vehicles} vehicles, calibration "
              f"{o.calibration_s:g} s, log {o.log}", flush=True)  # fmt: skip
        try:
            emulator.start()
        except EmulatorError as e:
            print(f"groundstation: {e}", file=sys.stderr)
            refused = emulator.proc is not None and emulator.proc.returncode == 2
            emulator.close()
            return 2 if refused else 1  # 2: it refused its options (e.g. a bad --firmware ELF)
        ports, mocap = emulator.ports, emulator.mocap_url
    elif mocap is None:
        print("groundstation: no --mocap given: vehicles cannot fly set points", file=sys.stderr)
    cfgs: tuple[VehicleConfig, ...] = tuple(
        c.renamed(n) for c, n in zip(default_vehicles(len(p.names)), p.names, strict=True)
    )
    if args.no_trim:
        from dataclasses import replace

        cfgs = tuple(replace(c, trim=None) for c in cfgs)
    opts = RuntimeOptions(
        vehicles=cfgs,
        links=tuple(VehiclePort(n, ports[n], p.protos[n], p.radio_keys.get(n)) for n in p.names),
        mocap_url=mocap,
        mocap_ids=tuple(p.ids.items()),
        mocap_bodies=tuple(p.bodies.items()),
        mavlink_url=args.mavlink,
        settings=p.settings,
        log_path=str(p.log),
        pair=p.pair,
        log_metadata=_fault_metadata(p),
    )
    print(f"runtime: {p.settings.rate_hz:g} Hz, log {p.log}; links: "
          + ", ".join(f"{n}={ports[n]} ({p.protos[n]})" for n in p.names), flush=True)  # fmt: skip
    if p.faults:
        print("faults: " + "; ".join(f"{n}: {', '.join(d)}" for n, d in p.faults.items()))
    return _run(args, p, opts, emulator, RuntimeProcess)


def _fault_metadata(p: FlightPlan) -> tuple[tuple[str, str], ...]:
    """The emulator's --fault specs and what each vehicle gets, for the station's own log."""
    specs = [] if p.emulator is None else list(p.emulator.faults)
    if not specs:
        return ()
    return (("faults", " ".join(specs)), ("fault_lines", json.dumps(p.faults)))


def _run(args: argparse.Namespace, p: FlightPlan, opts: Any, emulator: Any, process: Any) -> int:
    client = process(opts)
    status = 0
    try:
        if p.script is not None:
            from groundstation.headless.run import run_script, summary_lines

            res = run_script(p.script, client, emulator, on_fail=args.on_fail)
            run = client.stop()
            for line in summary_lines(res, run):
                print(line)
            status = 0 if res.ok else 1
        else:
            try:
                from groundstation.tui.app import run_tui
            except ImportError as e:
                print(f"groundstation: the TUI is not available ({e}); use --headless SCRIPT",
                      file=sys.stderr)  # fmt: skip
                return 2
            title = "quadlink — emulator" if emulator is not None else "quadlink"
            run_tui(client, title=title, faults=p.faults)
    except KeyboardInterrupt:
        print("interrupted: stopping", file=sys.stderr)
        status = 130
    finally:
        run = client.stop()
        if emulator is not None:
            emulator.close()
        if run is not None and p.script is None:
            print(f"log {run.log_path}")
    return status
