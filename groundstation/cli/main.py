"""`groundstation`: the operator's program.

    groundstation --emulate [--vehicles 2] [--calibration-s 5]     TUI on the emulator
    groundstation --port quad1=/dev/ttyUSB0 [--port quad2=…] --mocap udp://0.0.0.0:14560
    groundstation --headless SCRIPT (--emulate … | --port …)        a flight script, no UI
    groundstation --emulate --pair quad1:quad2                      coupling scenarios enabled
    groundstation log info LOG.mcap                                 summary of a log
    groundstation log recover BROKEN.mcap [-o FIXED.mcap]           salvage a crashed log
    groundstation plot LOG.mcap [MORE.mcap …] --out FIG.png [--kind …]  figures, overlays
    groundstation replay LOG.mcap [MORE.mcap …]                     the TUI fed from logs

--emulate starts `firmware-emu serve` on ptys as a subprocess (the IMU calibration shortened
to --calibration-s, default 5 s, instead of the real 40 s), connects to its stable symlinks and
its motion-capture feed, and stops it on exit. Logs (MCAP) go to logs/ by default: the ground
station's gs-TIME.mcap and, with --emulate, the emulator's beside it. Flight scripts: see
`groundstation.headless.script` (format in its docstring). Exit status of --headless: 0 if every
step passed, 1 if one failed, 2 for usage errors.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from groundstation.cli.errors import UsageError
from groundstation.cli.logs import _cmd_log_info
from groundstation.cli.pipes import run_piped


def _pairs(items: Sequence[str], what: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for it in items:
        name, sep, value = it.partition("=")
        if not sep or not name or not value:
            raise UsageError(f"{what} must look like NAME=VALUE, got {it!r}")
        out[name] = value
    return out


def _protocols(items: Sequence[str], names: Sequence[str]) -> dict[str, str]:
    default = "v2"
    per: dict[str, str] = {}
    for it in items:
        if "=" in it:
            per.update(_pairs([it], "--protocol"))
        else:
            default = it
    out = {n: per.get(n, default) for n in names}
    for n, p in out.items():
        if p not in ("v1", "v2"):
            raise UsageError(f"--protocol for {n} must be v1 or v2, got {p!r}")
    unknown = set(per) - set(names)
    if unknown:
        raise UsageError(f"--protocol names unknown vehicles: {', '.join(sorted(unknown))}")
    return out


def _mocap_ids(items: Sequence[str]) -> tuple[dict[int, str], dict[str, str]]:
    """--mocap-id NAME=ID: a number is a MAVLink system id (udp://), anything else a rigid body
    name (libmotioncapture: vicon://, optitrack://, …); (ids → vehicle, bodies → vehicle)."""
    ids: dict[int, str] = {}
    bodies: dict[str, str] = {}
    for n, v in _pairs(items, "--mocap-id").items():
        if v.isdigit():
            ids[int(v)] = n
        else:
            bodies[v] = n
    return ids, bodies


def _fly(args: argparse.Namespace) -> int:
    from groundstation.runtime.emulator import Emulator, EmulatorOptions
    from groundstation.runtime.errors import EmulatorError
    from groundstation.runtime.process import RuntimeProcess
    from groundstation.runtime.settings import RuntimeSettings
    from groundstation.runtime.shell import RuntimeOptions
    from groundstation.runtime.vehicle import VehiclePort
    from groundstation.station.config import VehicleConfig, default_vehicles
    from groundstation.station.validation import Geofence

    if not args.emulate and not args.port:
        raise UsageError("give --emulate, or --port NAME=URL for each vehicle (see --help)")
    if args.emulate and args.port:
        raise UsageError("--emulate and --port exclude each other")
    if args.firmware and not args.emulate:
        raise UsageError("--firmware needs --emulate (it is what the emulator's vehicles run)")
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
    emulator: Emulator | None = None
    pair = None
    if args.pair:
        from groundstation.scenarios.errors import PairError
        from groundstation.scenarios.pair import PairConfig, PairData

        try:
            pair = PairConfig.parse(args.pair, PairData.load(args.pair_data))
        except PairError as e:
            raise UsageError(str(e)) from None
    if args.emulate:
        names = [f"quad{i + 1}" for i in range(args.vehicles)]
        if pair is not None and not {pair.upper, pair.lower} <= set(names):
            raise UsageError(f"--pair {args.pair}: the emulator's vehicles are {', '.join(names)}")
        protos = _protocols(args.protocol, names)
        if len(set(protos.values())) > 1:
            raise UsageError("the emulator serves one protocol for every vehicle")
        firmware = Path(args.firmware) if args.firmware else None
        if firmware is not None and not firmware.is_file():
            raise UsageError(f"--firmware {firmware}: no such file")
        emu_log = log.with_name(log.stem + "-emu.mcap")
        emulator = Emulator(
            EmulatorOptions(
                vehicles=args.vehicles,
                calibration_s=args.calibration_s,
                protocol=protos[names[0]],
                link=args.link,
                log=emu_log,
                seed=args.seed,
                couple=None if pair is None else f"{pair.upper}:{pair.lower}",
                firmware=firmware,
            )
        )
        print(
            f"starting firmware-emu serve: {args.vehicles} vehicles, calibration "
            f"{args.calibration_s:g} s, log {emu_log}",
            flush=True,
        )
        try:
            emulator.start()
        except EmulatorError as e:
            print(f"groundstation: {e}", file=sys.stderr)
            refused = emulator.proc is not None and emulator.proc.returncode == 2
            return 2 if refused else 1  # 2: it refused its options (e.g. a bad --firmware ELF)
        ports = emulator.ports
        mocap = emulator.mocap_url
    else:
        ports = _pairs(args.port, "--port")
        names = list(ports)
        protos = _protocols(args.protocol, names)
        if pair is not None and not {pair.upper, pair.lower} <= set(names):
            raise UsageError(f"--pair {args.pair}: no --port for {pair.upper} or {pair.lower}")
        mocap = args.mocap
        if mocap is None:
            print(
                "groundstation: no --mocap given: vehicles cannot fly set points", file=sys.stderr
            )
    ids, bodies = _mocap_ids(args.mocap_id)
    if args.mavlink is not None:
        from groundstation.mavlink.link import check_url

        check_url(args.mavlink)  # MavlinkError is a ValueError: a usage error
    if script is not None:
        unknown = script.vehicles() - set(names)
        if unknown:
            if emulator is not None:
                emulator.close()
            raise UsageError(f"the script names unknown vehicles: {', '.join(sorted(unknown))}")
    cfgs: tuple[VehicleConfig, ...] = tuple(
        c.renamed(n) for c, n in zip(default_vehicles(len(names)), names, strict=True)
    )
    if args.no_trim:
        from dataclasses import replace

        cfgs = tuple(replace(c, trim=None) for c in cfgs)
    settings = RuntimeSettings(
        rate_hz=args.rate,
        baud=args.baud,
        geofence=Geofence.parse(args.geofence) if args.geofence else Geofence(),
        scheduling=args.scheduling,
    )
    opts = RuntimeOptions(
        vehicles=cfgs,
        links=tuple(VehiclePort(n, ports[n], protos[n]) for n in names),
        mocap_url=mocap,
        mocap_ids=tuple(ids.items()),
        mocap_bodies=tuple(bodies.items()),
        mavlink_url=args.mavlink,
        settings=settings,
        log_path=str(log),
        pair=pair,
    )
    print(
        f"runtime: {settings.rate_hz:g} Hz, log {log}; links: "
        + ", ".join(f"{n}={ports[n]} ({protos[n]})" for n in names),
        flush=True,
    )
    client = RuntimeProcess(opts)
    status = 0
    try:
        if script is not None:
            from groundstation.headless.run import run_script, summary_lines

            res = run_script(script, client, emulator, on_fail=args.on_fail)
            run = client.stop()
            for line in summary_lines(res, run):
                print(line)
            status = 0 if res.ok else 1
        else:
            try:
                from groundstation.tui.app import run_tui
            except ImportError as e:
                print(
                    f"groundstation: the TUI is not available ({e}); use --headless SCRIPT",
                    file=sys.stderr,
                )
                return 2
            title = "quadlink — emulator" if emulator is not None else "quadlink"
            run_tui(client, title=title)
    except KeyboardInterrupt:
        print("interrupted: stopping", file=sys.stderr)
        status = 130
    finally:
        run = client.stop()
        if emulator is not None:
            emulator.close()
        if run is not None and script is None:
            print(f"log {run.log_path}")
    return status


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="groundstation",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--emulate", action="store_true", help="fly the emulator (firmware-emu serve)")
    p.add_argument("--vehicles", type=int, default=2, help="with --emulate (default 2)")
    p.add_argument(
        "--calibration-s",
        type=float,
        default=5.0,
        help="with --emulate: IMU calibration delay [s] (default 5; real: 40)",
    )
    p.add_argument("--link", default="node-to-node", help="with --emulate: link preset")
    p.add_argument(
        "--firmware",
        default=None,
        metavar="ELF",
        help="with --emulate: the vehicles run this AVR ELF under simavr (firmware-emu serve "
        "--firmware) instead of the firmware twin; the ELF calibrates as it was built",
    )
    p.add_argument("--seed", type=int, default=0, help="with --emulate")
    p.add_argument(
        "--port",
        action="append",
        default=[],
        metavar="NAME=URL",
        help="a vehicle's serial port (device, pty, socket://, loop://)",
    )
    p.add_argument(
        "--mocap",
        default=None,
        metavar="URL",
        help="udp://HOST:PORT, or through libmotioncapture vicon://HOST, optitrack://HOST, "
        "qualisys://HOST, vrpn://HOST, mock://",
    )
    p.add_argument(
        "--mocap-id",
        action="append",
        default=[],
        metavar="NAME=ID",
        help="a vehicle's body: its MAVLink system id (udp://; default 1, 2, … in order) or "
        "its rigid body name (libmotioncapture; default the vehicle's name), e.g. quad1=cf1",
    )
    p.add_argument(
        "--mavlink",
        default=None,
        metavar="URL",
        help="MAVLink bridge to ground control stations, pymavlink's syntax: "
        "udpout:127.0.0.1:14550, udpin:0.0.0.0:14550, tcpin:0.0.0.0:5760",
    )
    p.add_argument("--protocol", action="append", default=[], metavar="[NAME=]v1|v2")
    p.add_argument("--rate", type=float, default=20.0, help="HL loop rate [Hz] (default 20)")
    p.add_argument("--baud", type=int, default=19200)
    p.add_argument(
        "--geofence",
        default=None,
        metavar="X0,X1,Y0,Y1,Z0,Z1",
        help="set points must lie in this box [m] (default ±3, ±3, 0…2.5)",
    )
    p.add_argument("--no-trim", action="store_true", help="thesis PD only (no integral trim)")
    p.add_argument(
        "--pair",
        default=None,
        metavar="UPPER:LOWER",
        help="these two vehicles carry the coupling assembly (coupling scenarios: "
        "static-coupling, intercept); with --emulate the emulator's vehicles carry it too",
    )
    p.add_argument(
        "--pair-data",
        default=None,
        metavar="FILE",
        help="the pair's measured data (JSON, see groundstation/scenarios/pair.py; "
        "default: the HORC250 pair)",
    )
    p.add_argument(
        "--scheduling",
        default="fifo",
        choices=["fifo", "nice", "normal"],
        help="runtime process priority (fifo needs root or CAP_SYS_NICE)",
    )
    p.add_argument("--log", default=None, help="MCAP path (default logs/gs-TIME.mcap)")
    p.add_argument("--headless", default=None, metavar="SCRIPT", help="run a flight script")
    p.add_argument(
        "--on-fail",
        default="land",
        choices=["land", "kill", "none"],
        help="with --headless: what to do with flying vehicles when a step fails",
    )
    p.set_defaults(func=_fly)
    sub = p.add_subparsers(dest="command")
    log = sub.add_parser("log", help="inspect MCAP logs")
    log_sub = log.add_subparsers(dest="log_command", required=True)
    info = log_sub.add_parser("info", help="summary of a log")
    info.add_argument("log")
    info.set_defaults(func=_cmd_log_info)
    from groundstation.cli.logs import register

    register(sub, log_sub)  # log recover, plot, replay (groundstation/cli/logs.py)
    return p


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (UsageError, ValueError) as e:
        print(f"groundstation: {e}", file=sys.stderr)
        return 2


def main(argv: Sequence[str] | None = None) -> int:
    """The program (console script, `python -m groundstation`); a closed stdout pipe ends it quietly
    (`groundstation.cli.pipes`)."""
    return run_piped(_main, argv)


if __name__ == "__main__":
    raise SystemExit(main())
