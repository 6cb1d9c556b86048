"""`firmware-emu`: the vehicle side from the command line.

firmware-emu list
firmware-emu sim SCENARIO [--seed N] [--duration S] [--out logs/NAME.mcap]
                          [--csv FILE] [--plot FILE.png] [--calibration-s S] [--quiet]
                          [--kp X[,Y,Z]] [--kd X[,Y,Z]] [--hl-rate HZ] [--fw FIELD=VALUE ...]
                          [--firmware ELF]   (the flight ELF under simavr instead of the twin)
firmware-emu serve [--vehicles N] [--firmware ELF] ...
firmware-emu serve|sim … --fault SPEC …   (loss=5%, ber=1e-4, latency=20ms±5ms, outage@30s+3s:quad1,
                          outage@~60s+2s, mocap-dropout@40s+2s:quad2, restart@60s; see --help)
firmware-emu compare A.mcap B.mcap [C.mcap ...]   (first = baseline)
firmware-emu sweep SPEC.toml [--scheduler tcp://HOST:8786]   (runs on Dask, a CSV row per run)
firmware-emu sweep report TABLE.csv [--x AXIS [--y AXIS]]  (success, median/IQR, figure)
firmware-emu tune SPEC.toml                                   (gain search, Optuna TPE on Dask)
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from firmware_emu.cli.choices import FAULT_HELP, SCENARIO_NAMES, SERVE_SCENARIO_NAMES
from firmware_emu.cli.sim import cmd_compare, cmd_sim, gain_list
from groundstation.cli.pipes import run_piped


def _cmd_list(_: argparse.Namespace) -> int:
    from firmware_emu.scenarios import SCENARIOS

    print("luukkonen2011       open-loop validation profile (Luukkonen 2011 §3), RK4 vs RK45")
    for name, make in SCENARIOS.items():
        spec = make()
        fig = f" [thesis fig {spec.figure}]" if spec.figure else ""
        print(f"{name:<19} {spec.description}{fig}")
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from firmware_emu.serve.options import DEFAULT_LINK_DIR, DEFAULT_MOCAP_PORT, ServeOptions
    from firmware_emu.serve.server import serve

    opts = ServeOptions(
        vehicles=args.vehicles,
        protocol=args.protocol,
        link=args.link,
        baud=args.baud,
        devices=list(args.device),
        scenario=args.scenario,
        calibration_s=args.calibration_s,
        link_dir=Path(args.link_dir) if args.link_dir else DEFAULT_LINK_DIR,
        mocap_port=args.mocap_port or DEFAULT_MOCAP_PORT,
        log=Path(args.log) if args.log else None,
        seed=args.seed,
        duration_s=args.duration,
        couple=args.couple,
        scheduling=args.scheduling,
        reset_cause=args.reset_cause,
        firmware=Path(args.firmware) if args.firmware else None,
        faults=list(args.fault),
        restart_count=args.restart_count,
        restart_offset_s=args.restart_offset_s,
        radio_keys=list(args.radio_key),
    )
    if args.check:
        from firmware_emu.serve.check import check_serve

        return check_serve(opts)
    return serve(opts)


def _cmd_pair_data(args: argparse.Namespace) -> int:
    from firmware_emu.physics.vehicles import get_vehicle
    from firmware_emu.scenarios.coupling import static_coupling
    from firmware_emu.sim.coupling import pair_data

    cs = static_coupling().coupling
    assert cs is not None
    data = pair_data(get_vehicle(args.upper), get_vehicle(args.lower), cs)
    text = data.to_json() + "\n"
    if args.out:
        Path(args.out).write_text(text)
        print(f"wrote {args.out}")
    else:
        sys.stdout.write(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="firmware-emu",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the scenarios").set_defaults(func=_cmd_list)
    s = sub.add_parser("sim", help="run a scenario in lockstep, headless")
    s.add_argument("scenario", choices=SCENARIO_NAMES)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--duration", type=float, default=None, help="flight seconds (override)")
    s.add_argument("--out", default=None, help="MCAP path (default logs/SCENARIO-seedN.mcap)")
    s.add_argument("--csv", default=None, help="CSV path (default beside the MCAP)")
    s.add_argument("--plot", default=None, help="PNG path (default beside the MCAP)")
    s.add_argument(
        "--calibration-s",
        type=float,
        default=None,
        help="autopilot calibration delay after boot (default 40 s, as the thesis)",
    )
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument(
        "--firmware",
        default=None,
        metavar="ELF",
        help="fly every vehicle with this AVR ELF (make firmware: firmware/build/avr/"
        "quadlink_apm.elf) under simavr instead of the firmware twin; simulated time is AVR "
        "cycles at 16 MHz. The ELF calibrates as it was built (--calibration-s then only says "
        "how long, for the arming deadline); --fw does not apply",
    )
    g = s.add_argument_group(
        "gains and parameters",
        "Any of these adds a tag to the default file names (logs/SCENARIO-seedN-kp1-hl10…) "
        "and goes into the log's metadata; compare runs with `firmware-emu compare`.",
    )
    g.add_argument(
        "--kp",
        type=gain_list,
        default=None,
        metavar="X[,Y,Z]",
        help="ground-station position P gains [1/s²], one number for all axes (> 0; scenario "
        "default 2,2,2). Coupling scenarios fly their gain schedules (CouplingSpec.schedule, "
        "joint_schedule), which this does not change; it sets the gains flown outside them",
    )
    g.add_argument(
        "--kd",
        type=gain_list,
        default=None,
        metavar="X[,Y,Z]",
        help="ground-station position D gains [1/s] (>= 0; scenario default 1.7,1.7,2.4); "
        "as --kp for coupling scenarios",
    )
    g.add_argument(
        "--hl-rate",
        type=float,
        default=None,
        metavar="HZ",
        help="high-level (ground-station) loop rate, 10–100 Hz and 200/N (default 20)",
    )
    g.add_argument(
        "--fw",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="onboard autopilot parameter (AutopilotParams field, units in its name, "
        "e.g. rate_p_us=20,20,70 or angle_p=4,4,2.5) on every vehicle; repeatable; "
        "same syntax as `replay --override`",
    )
    s.add_argument("--fault", action="append", default=[], metavar="SPEC", help=FAULT_HELP)
    s.set_defaults(func=cmd_sim)
    c = sub.add_parser(
        "compare",
        help="compare runs' results (sim logs): a row per metric, a column per run",
        description="Reads each log's scenario result and metadata (scenario, seed, gains, "
        "overrides) and prints one table: a row per criterion and metric, a column per run, "
        "the first run the baseline. Against it each other run shows the ratio (×, run / "
        "baseline) where both are finite and the baseline is non-zero, else the difference "
        "(Δ, run − baseline). For the time series, overlay the runs with "
        "`groundstation plot A.mcap B.mcap --kind position`.",
    )
    c.add_argument(
        "logs", nargs="+", metavar="LOG.mcap", help="sim logs; the first is the baseline"
    )
    c.add_argument(
        "--match",
        default=None,
        metavar="GLOB",
        help="only metrics whose name matches, e.g. '*.rise_s' or 'quad1.leg1.*'",
    )
    c.add_argument(
        "--changed", action="store_true", help="only rows where some run differs from the baseline"
    )
    c.set_defaults(func=cmd_compare)
    v = sub.add_parser("serve", help="run the vehicles in real time behind virtual serial ports")
    v.add_argument("--vehicles", type=int, default=1)
    v.add_argument("--protocol", choices=["v1", "v2"], default="v2")
    v.add_argument(
        "--link",
        choices=["node-to-node", "broadcast", "perfect"],
        default="node-to-node",
        help="XBee link model preset",
    )
    v.add_argument("--baud", type=int, default=19200)
    v.add_argument(
        "--device",
        action="append",
        default=[],
        help="serve on this serial device instead of a pty (once per vehicle)",
    )
    v.add_argument(
        "--scenario",
        default=None,
        choices=SERVE_SCENARIO_NAMES,
        help="place the vehicles as this scenario does",
    )
    v.add_argument(
        "--calibration-s",
        type=float,
        default=40.0,
        help="IMU calibration delay after boot (default 40 s, as the thesis)",
    )
    v.add_argument(
        "--link-dir",
        default=None,
        help="folder for stable per-vehicle symlinks (default /tmp/quadlink-emu)",
    )
    v.add_argument("--mocap-port", type=int, default=None, help="UDP port for motion capture")
    v.add_argument("--log", default=None, help="MCAP path (default logs/emu-TIME.mcap)")
    v.add_argument("--seed", type=int, default=0)
    v.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    v.add_argument(
        "--couple",
        default=None,
        metavar="UPPER:LOWER",
        help="these two vehicles carry the magnetic coupling assembly and can couple in flight "
        "(magnets, capture, wake), e.g. quad1:quad2",
    )
    v.add_argument(
        "--scheduling",
        default="normal",
        choices=["normal", "nice", "fifo"],
        help="the 200 Hz loop's scheduling class (fifo needs root or CAP_SYS_NICE; "
        "p99 period error ~5 ms normal vs ~0.1 ms fifo on a loaded 2-core box)",
    )
    v.add_argument(
        "--reset-cause",
        default="power_on",
        choices=["power_on", "external", "brown_out", "watchdog"],
        help="the vehicles boot as after this reset (their telemetry reports it; e.g. watchdog: "
        "a firmware hang, brown-out: battery sag)",
    )
    v.add_argument(
        "--firmware",
        default=None,
        metavar="ELF",
        help="fly every vehicle with this AVR ELF under simavr (one simulated chip per "
        "vehicle, in real time) instead of the firmware twin; protocol v2; the ELF's own "
        "calibration and reset causes",
    )
    v.add_argument("--fault", action="append", default=[], metavar="SPEC", help=FAULT_HELP)
    v.add_argument(
        "--check",
        action="store_true",
        help="check the options (and faults) and print the faults, start nothing; exit 2 if bad",
    )
    v.add_argument(
        "--radio-key",
        action="append",
        default=[],
        metavar="NAME=KEYFILE",
        help="this vehicle takes authenticated v2 frames only, under the key file's radio key "
        "(groundstation keys new NAME); repeatable; unauthenticated, forged or stale frames are "
        "counted and dropped",
    )
    v.add_argument("--restart-count", type=int, default=0, help=argparse.SUPPRESS)
    v.add_argument("--restart-offset-s", type=float, default=0.0, help=argparse.SUPPRESS)
    v.set_defaults(func=_cmd_serve)
    d = sub.add_parser(
        "pair-data",
        help="the numbers the ground station needs of a coupling pair (JSON), from the models",
    )
    d.add_argument("--upper", default="horc250", help="vehicle parameter set (default horc250)")
    d.add_argument("--lower", default="horc250")
    d.add_argument("--out", default=None, help="write here (default stdout)")
    d.set_defaults(func=_cmd_pair_data)
    from firmware_emu.cli.replay import add_command

    add_command(sub)  # firmware-emu replay LOG (firmware_emu/regression/rerun.py)
    from firmware_emu.cli.sweep import add_command as add_sweep

    add_sweep(sub)  # firmware-emu sweep SPEC, sweep report TABLE, tune SPEC (firmware_emu/sweep)
    return p


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except KeyError as e:
        print(f"firmware-emu: {e.args[0]}", file=sys.stderr)
        return 2


def main(argv: Sequence[str] | None = None) -> int:
    """The program (console script, `python -m firmware_emu`); a closed stdout pipe ends it quietly
    (`groundstation.cli.pipes`)."""
    return run_piped(_main, argv)


if __name__ == "__main__":
    raise SystemExit(main())
