"""`firmware-emu sim` and `firmware-emu compare`: the lockstep runs and their comparison.

The shells of `cli.py`'s two research commands: parse and check the run's overrides
(`sim_overrides`, refused before anything runs), run the scenario, write MCAP/CSV/PNG; read the
runs' result records back and print `compare.py`'s table.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

DEFAULT_LOG_DIR = Path("logs")


def _paths(args: argparse.Namespace) -> tuple[Path, Path, Path]:
    stem = f"{args.scenario}-seed{args.seed}"
    tag = _override_tag(args)
    if tag:  # never overwrite the default run's log with a retuned one
        stem += f"-{tag}"
    out = Path(args.out) if args.out else DEFAULT_LOG_DIR / f"{stem}.mcap"
    csv = Path(args.csv) if args.csv else out.with_suffix(".csv")
    png = Path(args.plot) if args.plot else out.with_suffix(".png")
    return out, csv, png


class _RefusedError(Exception):
    """A command line the sim refuses before running anything (exit code 2)."""


def gain_list(text: str) -> tuple[float, ...]:
    """`2` → (2, 2, 2); `2,2,3` → (2, 2, 3); refuses what is not numbers."""
    try:
        vals = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or X,Y,Z") from None
    return vals * 3 if len(vals) == 1 else vals


def _num(v: float) -> str:
    return f"{v:g}"


def _triple(vals: Sequence[float], sep: str = ",") -> str:
    if len(set(vals)) == 1:
        return _num(vals[0])
    return sep.join(_num(v) for v in vals)


def _fw_overrides(args: argparse.Namespace) -> dict[str, Any]:
    from firmware_emu.autopilot.params import AutopilotParams
    from firmware_emu.regression.errors import ReplayError
    from firmware_emu.regression.rerun import parse_overrides
    from firmware_emu.sim.overrides import FW_FIXED

    tunable = sorted({f.name for f in dataclasses.fields(AutopilotParams)} - set(FW_FIXED))
    for it in args.fw:
        name, sep, _ = it.partition("=")
        if not sep or name not in tunable:
            why = f"cannot be changed in a run ({FW_FIXED[name]})" if name in FW_FIXED else ""
            raise _RefusedError(
                f"--fw must be FIELD=VALUE with FIELD an AutopilotParams field (units in the "
                f"name, per-axis fields as X,Y,Z); got {it!r} {why}\nvalid fields: "
                + ", ".join(tunable)
            )
    try:
        return parse_overrides(args.fw)
    except ReplayError as e:
        raise _RefusedError(str(e).replace("--override", "--fw")) from None


def _override_tag(args: argparse.Namespace) -> str:
    """A short, readable tag of the overrides for file names ("kp1-kd1.7-hl10-fw3f2a9c")."""
    if getattr(args, "scenario", "") == "luukkonen2011":
        return ""
    parts = []
    if args.kp is not None:
        parts.append("kp" + _triple(args.kp, "_"))
    if args.kd is not None:
        parts.append("kd" + _triple(args.kd, "_"))
    if args.hl_rate is not None:
        parts.append("hl" + _num(args.hl_rate))
    if args.fw:
        text = json.dumps(_fw_overrides(args), sort_keys=True)
        parts.append("fw" + hashlib.sha1(text.encode()).hexdigest()[:6])
    if getattr(args, "firmware", None):
        parts.append("elf")
    if getattr(args, "fault", None):
        parts.append("faults" + hashlib.sha1(" ".join(args.fault).encode()).hexdigest()[:6])
    return "-".join(parts)


def cmd_sim(args: argparse.Namespace) -> int:
    try:
        spec, fw = _sim_setup(args)
    except _RefusedError as e:
        print(f"firmware-emu sim: {e}", file=sys.stderr)
        return 2
    out, csv_path, png = _paths(args)
    t0 = time.perf_counter()
    if args.scenario == "luukkonen2011":
        ok = _sim_open_loop(args, out, csv_path, png)
    else:
        assert spec is not None
        ok = _sim_closed_loop(args, spec, fw, out, csv_path, png)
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


def _sim_setup(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    """The scenario with the command line's gains and rates, and the `--fw` overrides; refuses
    (`_RefusedError`) before anything runs or is written."""
    from firmware_emu.scenarios import get_scenario
    from firmware_emu.sim.errors import SimSetupError
    from firmware_emu.sim.overrides import check_fw_overrides, with_gains, with_hl_rate

    if args.seed < 0:
        raise _RefusedError(f"--seed must be 0 or more, got {args.seed}")
    if args.duration is not None and not 0 < args.duration < float("inf"):
        raise _RefusedError(f"--duration must be > 0 s, got {args.duration:g}")
    if args.calibration_s is not None and not 0 <= args.calibration_s < float("inf"):
        raise _RefusedError(f"--calibration-s must be >= 0 s, got {args.calibration_s:g}")
    tuned = args.kp is not None or args.kd is not None or args.hl_rate is not None or args.fw
    if args.scenario == "luukkonen2011":
        if getattr(args, "firmware", None):
            raise _RefusedError("luukkonen2011 is open loop: no autopilot to put an ELF in")
        if tuned:
            raise _RefusedError("luukkonen2011 is open loop: no gains, no HL loop, no autopilot")
        return None, {}
    fw = _fw_overrides(args)
    if getattr(args, "firmware", None):
        _check_firmware(args, fw)
    spec = get_scenario(args.scenario)
    if args.calibration_s is not None:
        spec = dataclasses.replace(spec, calibration_s=args.calibration_s)
    try:
        spec = with_gains(spec, args.kp, args.kd)
        if args.hl_rate is not None:
            spec = with_hl_rate(spec, args.hl_rate)
        check_fw_overrides(spec, fw)
    except SimSetupError as e:
        raise _RefusedError(str(e)) from None
    return _with_faults(spec, args), fw


def _with_faults(spec: Any, args: argparse.Namespace) -> Any:
    """`spec`, its `--fault`s checked now (refused before anything starts); `_faults` gives
    them to the run."""
    _faults(spec, args)
    return spec


def _faults(spec: Any, args: argparse.Namespace) -> Any:
    """The run's `LockstepFaults` (firmware_emu.faults.lockstep), or None without `--fault`."""
    if not getattr(args, "fault", None):
        return None
    from firmware_emu.faults.errors import FaultSpecError
    from firmware_emu.faults.lockstep import lockstep_faults

    try:
        return lockstep_faults(spec.link, args.fault, [v.name for v in spec.vehicles], args.seed)
    except FaultSpecError as e:
        raise _RefusedError(str(e)) from None


def _check_firmware(args: argparse.Namespace, fw: dict[str, Any]) -> None:
    """``--firmware ELF``: refuse what the chip cannot run, and what cannot change an ELF."""
    from firmware_emu.hil.errors import HilError
    from firmware_emu.hil.vehicle import check_elf

    if fw:
        raise _RefusedError("--fw changes the firmware twin's parameters; an ELF flies as built")
    try:
        check_elf(Path(args.firmware))
    except HilError as e:
        raise _RefusedError(str(e)) from None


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
        "kp": ",".join(_num(v) for v in spec.gains.kp),
        "kd": ",".join(_num(v) for v in spec.gains.kd),
        "hl_rate_hz": _num(spec.hl_rate_hz),
        "fw_overrides": json.dumps(fw, sort_keys=True),
        "overrides": tag or "none",
        "gain_schedule": "yes" if spec.coupling is not None else "no",
    }


def _describe_run(args: argparse.Namespace, spec: Any, fw: dict[str, Any]) -> list[str]:
    g = spec.gains
    lines = [
        f"gains: kp = {_triple(g.kp)}, kd = {_triple(g.kd)} (x, y, z)"
        + (" [--kp/--kd]" if args.kp is not None or args.kd is not None else " [scenario]"),
        f"HL loop: {_num(spec.hl_rate_hz)} Hz"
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
) -> bool:
    from firmware_emu.sim.log import SimLog
    from firmware_emu.sim.outputs import plot_recording, recording_series, write_states_csv
    from firmware_emu.sim.runner import SimConfig, run_scenario

    faults = _faults(spec, args)
    more = {} if faults is None else {"links": faults.links, "mocap_hidden": faults.mocap_hidden}
    cfg = SimConfig(seed=args.seed, flight_s=args.duration, fw_overrides=fw, **more)
    described = _describe_run(args, spec, fw)
    for line in described:
        print(line)
    meta = _run_metadata(spec, args.seed, fw, _override_tag(args))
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
    write_states_csv(csv_path, recording_series(run.recording))
    if run.recording.t_flight_start == run.recording.t_flight_start:  # not NaN: it flew
        plot_recording(run.recording, png, f"{spec.name} (seed {args.seed})")
    else:  # e.g. the ARM command lost to a --fault: nothing flew, nothing to draw
        print(f"no figure: the flight never started (see the events in {out})")
    print(run.result.report(spec.expect))
    if _override_tag(args):
        print("\n".join(f"  {line}" for line in described))
    speed = run.sim_seconds / wall
    print(f"simulated {run.sim_seconds:.1f} s in {wall:.2f} s ({speed:.0f}x real time)")
    return bool(spec.expect.reproduced(run.result))  # exit 0: the expected outcome was seen


def read_run(path: Path) -> Any:
    """A log's metadata and result record, as `compare.RunRecord` (the file I/O of compare)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    from firmware_emu.sim.compare import run_from_log
    from firmware_emu.sim.errors import CompareError
    from groundstation.mcaplog.errors import McapLogError
    from groundstation.mcaplog.reader import read_messages
    from groundstation.mcaplog.recover import check_mcap
    from groundstation.mcaplog.topics import SCENARIO_RESULT_TOPIC

    try:
        check_mcap(path)  # not MCAP at all: refused; a truncated one still has its result
    except McapLogError as e:
        raise CompareError(str(e)) from None
    meta: dict[str, str] = {}
    try:
        with path.open("rb") as f:
            for rec in make_reader(f).iter_metadata():
                if rec.name == "quadlink":
                    meta.update(rec.metadata)
    except (McapError, OSError, ValueError, EOFError, AssertionError):
        pass  # no summary (a crashed writer): the result record may still be there
    try:
        results = [m.data for m in read_messages(path, [SCENARIO_RESULT_TOPIC])]
    except (McapLogError, McapError, OSError, ValueError) as e:
        raise CompareError(f"{path}: not a readable MCAP log ({e})") from None
    return run_from_log(str(path), meta, results)


def cmd_compare(args: argparse.Namespace) -> int:
    from firmware_emu.sim.compare import compare_table
    from firmware_emu.sim.errors import CompareError

    if len(args.logs) < 2:
        print("firmware-emu compare: give at least two logs (the first is the baseline)",
              file=sys.stderr)  # fmt: skip
        return 2
    try:
        runs = [read_run(Path(p)) for p in args.logs]
    except CompareError as e:
        print(f"firmware-emu compare: {e}", file=sys.stderr)
        return 2
    print(compare_table(runs, match=args.match, changed_only=args.changed))
    return 0
