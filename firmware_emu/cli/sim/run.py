"""`firmware-emu sim`: run the checked scenario and write its MCAP, CSV and PNG.

The open-loop validation profile (luukkonen2011) or a closed-loop lockstep run (the twin, or
the flight ELF under simavr with `--firmware`), with a progress bar unless `--quiet`; then the
result's report and the exit code: 0 when the expected outcome was seen.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from firmware_emu.cli.sim.errors import RefusedError
from firmware_emu.cli.sim.options import (
    num,
    output_paths,
    override_tag,
    run_faults,
    sim_setup,
    triple,
)

if TYPE_CHECKING:
    from groundstation.figures.worker import FigureWorker


def _warn(text: str) -> None:
    print(f"firmware-emu sim: {text}", file=sys.stderr)


def cmd_sim(args: argparse.Namespace) -> int:
    from groundstation.figures.worker import FigureWorker

    # a closed-loop run's PNG is drawn by a worker process started now: matplotlib's import
    # while the run flies, the drawing while the CSV is written (groundstation.figures.worker)
    figures = None if args.scenario == "luukkonen2011" else FigureWorker.start(warn=_warn)
    try:
        try:
            spec, fw = sim_setup(args)
        except RefusedError as e:
            print(f"firmware-emu sim: {e}", file=sys.stderr)
            return 2
        out, csv_path, png = output_paths(args)
        t0 = time.perf_counter()
        if figures is None:
            ok = _sim_open_loop(args, out, csv_path, png)
        else:
            assert spec is not None
            ok = _sim_closed_loop(args, spec, fw, out, csv_path, png, figures)
    finally:
        if figures is not None:
            figures.close()  # a worker given no job (refused, nothing flew) ends here
    wall = time.perf_counter() - t0
    print(f"wall time {wall:.2f} s")
    print(f"log:    {out}\ncsv:    {csv_path}\nfigure: {png}")
    return 0 if ok else 1


def _sim_open_loop(args: argparse.Namespace, out: Path, csv_path: Path, png: Path) -> bool:

    from firmware_emu.scenarios.openloop import run_luukkonen
    from firmware_emu.sim.log import SimLog
    from firmware_emu.sim.outputs import write_states_csv
    from groundstation.figures.plots import PositionSeries, plot_positions
    from groundstation.mcaplog import payloads
    from groundstation.mcaplog.payloads import log_time_ns
    from groundstation.mcaplog.topics import VehicleTopics

    run = run_luukkonen(duration_s=args.duration or 2.0, seed=args.seed)
    log = SimLog(out, metadata={"scenario": "luukkonen2011", "seed": str(args.seed)})
    tp = VehicleTopics.of("quad1")
    for t, y, w in zip(run.t, run.states, run.omega, strict=True):
        tn = log_time_ns(float(t))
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


def _onboard(args: argparse.Namespace, spec: Any) -> Any:
    """What flies the vehicles: None (the twin) or one chip per vehicle running the ELF."""
    if not getattr(args, "firmware", None):
        return None
    from firmware_emu.hil.vehicle import DEFAULT_CALIBRATION_S, chip_onboard

    cal = args.calibration_s if args.calibration_s is not None else DEFAULT_CALIBRATION_S
    return chip_onboard(
        Path(args.firmware), threaded=len(spec.vehicles) > 1, calibration_delay_s=cal
    )


def _run_metadata(spec: Any, seed: int, fw: dict[str, Any], tag: str) -> dict[str, str]:
    """The log's `quadlink` metadata: what ran, with which gains and overrides."""
    return {
        "scenario": spec.name,
        "seed": str(seed),
        "kp": ",".join(num(v) for v in spec.gains.kp),
        "kd": ",".join(num(v) for v in spec.gains.kd),
        "hl_rate_hz": num(spec.hl_rate_hz),
        "fw_overrides": json.dumps(fw, sort_keys=True),
        "overrides": tag or "none",
        "gain_schedule": "yes" if spec.coupling is not None else "no",
    }


def _describe_run(args: argparse.Namespace, spec: Any, fw: dict[str, Any]) -> list[str]:
    g = spec.gains
    lines = [
        f"gains: kp = {triple(g.kp)}, kd = {triple(g.kd)} (x, y, z)"
        + (" [--kp/--kd]" if args.kp is not None or args.kd is not None else " [scenario]"),
        f"HL loop: {num(spec.hl_rate_hz)} Hz"
        + (" [--hl-rate]" if args.hl_rate is not None else " [scenario]"),
    ]
    if fw:
        lines.append("autopilot overrides (every vehicle): "
                     + ", ".join(f"{k}={v}" for k, v in fw.items()))  # fmt: skip
    if spec.coupling is not None and (args.kp is not None or args.kd is not None):
        lines.append(
            "note: this coupling scenario flies its gain schedules (CouplingSpec.schedule for "
            "the chaser's interception, joint_schedule for the stack), which --kp/--kd do not "
            "change; they set the station gains flown outside them (take-off, the target's "
            "flight, the chaser before its interception starts)"
        )
    return lines


def _sim_closed_loop(
    args: argparse.Namespace,
    spec: Any,
    fw: dict[str, Any],
    out: Path,
    csv_path: Path,
    png: Path,
    figures: FigureWorker,
) -> bool:
    from firmware_emu.sim.log import SimLog
    from firmware_emu.sim.outputs import figure_call, recording_series, write_states_csv
    from firmware_emu.sim.runner import SimConfig, run_scenario

    faults = run_faults(spec, args)
    more = {} if faults is None else {"links": faults.links, "mocap_hidden": faults.mocap_hidden}
    cfg = SimConfig(seed=args.seed, flight_s=args.duration, fw_overrides=fw, **more)
    described = _describe_run(args, spec, fw)
    for line in described:
        print(line)
    meta = _run_metadata(spec, args.seed, fw, override_tag(args))
    if getattr(args, "fault", None):
        from firmware_emu.faults.parse import parse_faults

        meta.update(parse_faults(args.fault, seed=args.seed).metadata())
    elf = getattr(args, "firmware", None)
    meta["firmware"] = str(elf) if elf else "twin"
    # fw/config + fw/trace make a log re-playable through the twin, which a chip's is not
    log = SimLog(out, metadata=meta, fw_trace=not elf)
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
        run = run_scenario(spec, cfg, log=log, progress=progress, onboard=_onboard(args, spec))
    finally:
        log.close()
        if bar is not None:
            bar.n = 100
            bar.close()
    wall = time.perf_counter() - t0
    flew = run.recording.t_flight_start == run.recording.t_flight_start  # not NaN
    if flew:  # drawn by the worker while the CSV is written
        fn, kwargs = figure_call(run.recording, png, f"{spec.name} (seed {args.seed})")
        figures.render(fn, **kwargs)
    write_states_csv(csv_path, recording_series(run.recording))
    if flew:
        figures.wait()
    else:  # e.g. the ARM command lost to a --fault: nothing flew, nothing to draw
        print(f"no figure: the flight never started (see the events in {out})")
    print(run.result.report(spec.expect))
    if override_tag(args):
        print("\n".join(f"  {line}" for line in described))
    speed = run.sim_seconds / wall
    print(f"simulated {run.sim_seconds:.1f} s in {wall:.2f} s ({speed:.0f}x real time)")
    return bool(spec.expect.reproduced(run.result))  # exit 0: the expected outcome was seen
