"""`groundstation`: the operator's program.

    groundstation --emulate [--vehicles 2] [--calibration-s 5]     TUI on the emulator
    groundstation --port quad1=/dev/ttyUSB0 [--port quad2=…] --mocap udp://0.0.0.0:14560
    groundstation --headless SCRIPT (--emulate … | --port …)        a flight script, no UI
    groundstation --emulate --pair quad1:quad2                      coupling scenarios enabled
    groundstation --emulate --fault loss=5% --fault outage@30s+3s:quad1   faults (see --fault)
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
from collections.abc import Sequence

from groundstation.cli.choices import LINK_PRESETS
from groundstation.cli.errors import UsageError
from groundstation.cli.pipes import run_piped


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="groundstation",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--emulate", action="store_true", help="fly the emulator (firmware-emu serve)")
    p.add_argument("--vehicles", type=int, default=None, help="with --emulate (default 2)")
    p.add_argument(
        "--calibration-s",
        type=float,
        default=None,
        help="with --emulate: IMU calibration delay [s] (default 5; real: 40)",
    )
    p.add_argument(
        "--link",
        default=None,
        choices=LINK_PRESETS,
        help="with --emulate: XBee link model preset (default node-to-node)",
    )
    p.add_argument(
        "--firmware",
        default=None,
        metavar="ELF",
        help="with --emulate: the vehicles run this AVR ELF under simavr (firmware-emu serve "
        "--firmware) instead of the firmware twin; the ELF calibrates as it was built",
    )
    p.add_argument("--seed", type=int, default=None, help="with --emulate (default 0)")
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="SPEC",
        help="with --emulate: a fault the emulator applies (firmware-emu serve --fault), "
        "repeatable: KIND[=VALUE][@WHEN][:VEHICLE], e.g. loss=5%%, ber=1e-4, latency=20ms±5ms, "
        "outage@30s+3s:quad1, outage@~60s+2s (random), mocap-dropout@40s+2s:quad2, restart@60s; "
        "checked before anything starts, shown in each vehicle's link panel",
    )
    p.add_argument(
        "--radio-key",
        action="append",
        default=[],
        metavar="NAME=KEYFILE",
        help="seal NAME's uplink (authenticated v2 frames: firmware/PROTOCOL.md) with the key "
        "file's radio key (groundstation keys new NAME; a name means ~/.config/quadlink/keys/"
        "NAME.key); repeatable. With --emulate the emulated vehicle takes sealed frames only",
    )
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
        "udpout:127.0.0.1:14550, udpin:127.0.0.1:14550, tcpin:127.0.0.1:5760. Loopback only "
        "unless --mavlink-remote (udpin:0.0.0.0:… is refused without it)",
    )
    p.add_argument(
        "--mavlink-key",
        default=None,
        metavar="FILE|NAME",
        help="require MAVLink 2 signing with this key file (or NAME in ~/.config/quadlink/keys; "
        "make one: groundstation keys new NAME): unsigned and replayed messages are refused",
    )
    p.add_argument(
        "--mavlink-remote",
        action="store_true",
        help="let the MAVLink bridge listen on or talk to other machines (warned about "
        "without --mavlink-key)",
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
    from groundstation.cli.logs import register

    register(sub, log_sub)  # log info, recover, plot, replay (groundstation/cli/logs.py)
    from groundstation.cli.keys import register as register_keys

    register_keys(sub)  # keys new, show, provision (groundstation/cli/keys.py)
    return p


def _fly(args: argparse.Namespace) -> int:
    from groundstation.cli.launch import fly

    return fly(args)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (UsageError, ValueError) as e:
        print(f"groundstation: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        raise  # stdout's reader gone: `run_piped` ends quietly (141)
    except OSError as e:  # a file or port the checks could not foresee: say which, no traceback
        print(f"groundstation: {e}", file=sys.stderr)
        return 1


def main(argv: Sequence[str] | None = None) -> int:
    """The program (console script, `python -m groundstation`); a closed stdout pipe ends it quietly
    (`groundstation.cli.pipes`)."""
    return run_piped(_main, argv)


if __name__ == "__main__":
    raise SystemExit(main())
