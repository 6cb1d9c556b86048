"""`firmware-emu`: the vehicle side from the command line.

firmware-emu list
firmware-emu sim SCENARIO [--seed N] [--duration S] [--out logs/NAME.mcap]
                          [--csv FILE] [--plot FILE.png] [--calibration-s S] [--quiet]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from firmware_emu.scenarios import get_scenario, scenario_names

DEFAULT_LOG_DIR = Path("logs")


def _paths(args: argparse.Namespace) -> tuple[Path, Path, Path]:
    stem = f"{args.scenario}-seed{args.seed}"
    out = Path(args.out) if args.out else DEFAULT_LOG_DIR / f"{stem}.mcap"
    csv = Path(args.csv) if args.csv else out.with_suffix(".csv")
    png = Path(args.plot) if args.plot else out.with_suffix(".png")
    return out, csv, png


def _cmd_list(_: argparse.Namespace) -> int:
    from firmware_emu.scenarios import SCENARIOS

    print("luukkonen2011       open-loop validation profile (Luukkonen 2011 §3), RK4 vs RK45")
    for name, make in SCENARIOS.items():
        spec = make()
        fig = f" [thesis fig {spec.figure}]" if spec.figure else ""
        print(f"{name:<19} {spec.description}{fig}")
    return 0


def _cmd_sim(args: argparse.Namespace) -> int:
    out, csv_path, png = _paths(args)
    t0 = time.perf_counter()
    if args.scenario == "luukkonen2011":
        ok = _sim_open_loop(args, out, csv_path, png)
    else:
        ok = _sim_closed_loop(args, out, csv_path, png)
    wall = time.perf_counter() - t0
    print(f"wall time {wall:.2f} s")
    print(f"log:    {out}\ncsv:    {csv_path}\nfigure: {png}")
    return 0 if ok else 1


def _sim_open_loop(args: argparse.Namespace, out: Path, csv_path: Path, png: Path) -> bool:

    from firmware_emu.openloop import run_luukkonen
    from firmware_emu.outputs import write_states_csv
    from firmware_emu.simlog import SimLog, ns
    from groundstation.mcaplog import payloads
    from groundstation.mcaplog.topics import VehicleTopics
    from groundstation.plots import PositionSeries, plot_positions

    run = run_luukkonen(duration_s=args.duration or 2.0, seed=args.seed)
    log = SimLog(out, metadata={"scenario": "luukkonen2011", "seed": str(args.seed)})
    tp = VehicleTopics.of("quad1")
    for t, y, w in zip(run.t, run.states, run.omega, strict=True):
        tn = ns(float(t))
        log.writer.write(tp.truth_pose, tn, payloads.pose_in_frame(tn, y[0:3], *y[6:9]))
        log.writer.write(
            tp.truth_state,
            tn,
            payloads.vehicle_state(float(t), y[0:3], y[3:6], y[6:9], y[9:12], w),
        )
    log.result(float(run.t[-1]), run.result)
    log.close()
    write_states_csv(csv_path, {"quad1": (run.t, run.states)})
    series = {
        "rk4": PositionSeries(run.t, run.states[:, :3]),
        "rk45": PositionSeries(run.t, run.reference[:, :3]),
    }
    plot_positions(series, png, title="Luukkonen (2011) validation profile, open loop")
    print(run.result.report())
    return run.result.passed


def _sim_closed_loop(args: argparse.Namespace, out: Path, csv_path: Path, png: Path) -> bool:
    from firmware_emu.outputs import plot_recording, recording_series, write_states_csv
    from firmware_emu.sim import SimConfig, run_scenario
    from firmware_emu.simlog import SimLog

    spec = get_scenario(args.scenario)
    if args.calibration_s is not None:
        spec = dataclasses.replace(spec, calibration_s=args.calibration_s)
    cfg = SimConfig(seed=args.seed, flight_s=args.duration)
    log = SimLog(out, metadata={"scenario": spec.name, "seed": str(args.seed)})
    bar = None
    progress = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=100, unit="%", desc=f"{spec.name} (sim)", file=sys.stderr)

        def progress(t: float, total: float) -> None:
            assert bar is not None
            bar.n = min(100, round(100 * t / max(total, 1e-9)))
            bar.refresh()

    t0 = time.perf_counter()
    try:
        run = run_scenario(spec, cfg, log=log, progress=progress)
    finally:
        log.close()
        if bar is not None:
            bar.n = 100
            bar.close()
    wall = time.perf_counter() - t0
    write_states_csv(csv_path, recording_series(run.recording))
    plot_recording(run.recording, png, f"{spec.name} (seed {args.seed})")
    print(run.result.report())
    speed = run.sim_seconds / wall
    print(f"simulated {run.sim_seconds:.1f} s in {wall:.2f} s ({speed:.0f}x real time)")
    return run.result.passed


def _cmd_serve(args: argparse.Namespace) -> int:
    from firmware_emu.serve import DEFAULT_LINK_DIR, DEFAULT_MOCAP_PORT, ServeOptions, serve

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
    )
    return serve(opts)


def _cmd_pair_data(args: argparse.Namespace) -> int:
    from firmware_emu.scenarios.coupling import static_coupling
    from firmware_emu.sim_coupling import pair_data
    from firmware_emu.vehicles import get_vehicle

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
    s.add_argument("scenario", choices=scenario_names())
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
    s.set_defaults(func=_cmd_sim)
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
        choices=[n for n in scenario_names() if n != "luukkonen2011"],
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
    v.set_defaults(func=_cmd_serve)
    d = sub.add_parser(
        "pair-data",
        help="the numbers the ground station needs of a coupling pair (JSON), from the models",
    )
    d.add_argument("--upper", default="horc250", help="vehicle parameter set (default horc250)")
    d.add_argument("--lower", default="horc250")
    d.add_argument("--out", default=None, help="write here (default stdout)")
    d.set_defaults(func=_cmd_pair_data)
    from firmware_emu.replay import add_command

    add_command(sub)  # firmware-emu replay LOG (firmware_emu/replay.py)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except KeyError as e:
        print(f"firmware-emu: {e.args[0]}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
