"""A run's command line, checked before anything runs or is written.

The scenario with the command line's gains and rates (`sim_setup`), the `--fw` overrides, the
`--fault`s and `--firmware` ELF refused with a `RefusedError` that says what is valid; the
override tag and the output paths derived from the arguments (never overwriting the default
run's log with a retuned one).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from firmware_emu.cli.sim.errors import RefusedError

DEFAULT_LOG_DIR = Path("logs")


def output_paths(args: argparse.Namespace) -> tuple[Path, Path, Path]:
    """The run's MCAP, CSV and PNG: `--out`/`--csv`/`--plot`, or named for the run in logs/."""
    stem = f"{args.scenario}-seed{args.seed}"
    tag = override_tag(args)
    if tag:  # never overwrite the default run's log with a retuned one
        stem += f"-{tag}"
    out = Path(args.out) if args.out else DEFAULT_LOG_DIR / f"{stem}.mcap"
    csv = Path(args.csv) if args.csv else out.with_suffix(".csv")
    png = Path(args.plot) if args.plot else out.with_suffix(".png")
    return out, csv, png


def gain_list(text: str) -> tuple[float, ...]:
    """`2` → (2, 2, 2); `2,2,3` → (2, 2, 3); refuses what is not numbers."""
    try:
        vals = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or X,Y,Z") from None
    return vals * 3 if len(vals) == 1 else vals


def num(v: float) -> str:
    """A number as the tags, metadata and descriptions write it (`%g`)."""
    return f"{v:g}"


def triple(vals: Sequence[float], sep: str = ",") -> str:
    """Per-axis values: one number if they are all equal, else `X<sep>Y<sep>Z`."""
    if len(set(vals)) == 1:
        return num(vals[0])
    return sep.join(num(v) for v in vals)


def fw_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """`--fw FIELD=VALUE ...` as AutopilotParams overrides; refuses fixed or unknown fields."""
    from firmware_emu.autopilot.params import AutopilotParams
    from firmware_emu.regression.errors import ReplayError
    from firmware_emu.regression.rerun import parse_overrides
    from firmware_emu.sim.overrides import FW_FIXED

    tunable = sorted({f.name for f in dataclasses.fields(AutopilotParams)} - set(FW_FIXED))
    for it in args.fw:
        name, sep, _ = it.partition("=")
        if not sep or name not in tunable:
            why = f"cannot be changed in a run ({FW_FIXED[name]})" if name in FW_FIXED else ""
            raise RefusedError(
                f"--fw must be FIELD=VALUE with FIELD an AutopilotParams field (units in the "
                f"name, per-axis fields as X,Y,Z); got {it!r} {why}\nvalid fields: "
                + ", ".join(tunable)
            )
    try:
        return parse_overrides(args.fw)
    except ReplayError as e:
        raise RefusedError(str(e).replace("--override", "--fw")) from None


def override_tag(args: argparse.Namespace) -> str:
    """A short, readable tag of the overrides for file names ("kp1-kd1.7-hl10-fw3f2a9c")."""
    if getattr(args, "scenario", "") == "luukkonen2011":
        return ""
    parts = []
    if args.kp is not None:
        parts.append("kp" + triple(args.kp, "_"))
    if args.kd is not None:
        parts.append("kd" + triple(args.kd, "_"))
    if args.hl_rate is not None:
        parts.append("hl" + num(args.hl_rate))
    if args.fw:
        text = json.dumps(fw_overrides(args), sort_keys=True)
        parts.append("fw" + hashlib.sha1(text.encode()).hexdigest()[:6])
    if getattr(args, "firmware", None):
        parts.append("elf")
    if getattr(args, "fault", None):
        parts.append("faults" + hashlib.sha1(" ".join(args.fault).encode()).hexdigest()[:6])
    return "-".join(parts)


def sim_setup(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    """The scenario with the command line's gains and rates, and the `--fw` overrides; refuses
    (`RefusedError`) before anything runs or is written."""
    from firmware_emu.scenarios import get_scenario
    from firmware_emu.sim.errors import SimSetupError
    from firmware_emu.sim.overrides import check_fw_overrides, with_gains, with_hl_rate

    if args.seed < 0:
        raise RefusedError(f"--seed must be 0 or more, got {args.seed}")
    if args.duration is not None and not 0 < args.duration < float("inf"):
        raise RefusedError(f"--duration must be > 0 s, got {args.duration:g}")
    if args.calibration_s is not None and not 0 <= args.calibration_s < float("inf"):
        raise RefusedError(f"--calibration-s must be >= 0 s, got {args.calibration_s:g}")
    tuned = args.kp is not None or args.kd is not None or args.hl_rate is not None or args.fw
    if args.scenario == "luukkonen2011":
        if getattr(args, "firmware", None):
            raise RefusedError("luukkonen2011 is open loop: no autopilot to put an ELF in")
        if tuned:
            raise RefusedError("luukkonen2011 is open loop: no gains, no HL loop, no autopilot")
        return None, {}
    fw = fw_overrides(args)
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
        raise RefusedError(str(e)) from None
    return _with_faults(spec, args), fw


def _with_faults(spec: Any, args: argparse.Namespace) -> Any:
    """`spec`, its `--fault`s checked now (refused before anything starts); `run_faults` gives
    them to the run."""
    run_faults(spec, args)
    return spec


def run_faults(spec: Any, args: argparse.Namespace) -> Any:
    """The run's `LockstepFaults` (firmware_emu.faults.lockstep), or None without `--fault`."""
    if not getattr(args, "fault", None):
        return None
    from firmware_emu.faults.errors import FaultSpecError
    from firmware_emu.faults.lockstep import lockstep_faults

    try:
        return lockstep_faults(spec.link, args.fault, [v.name for v in spec.vehicles], args.seed)
    except FaultSpecError as e:
        raise RefusedError(str(e)) from None


def _check_firmware(args: argparse.Namespace, fw: dict[str, Any]) -> None:
    """``--firmware ELF``: refuse what the chip cannot run, and what cannot change an ELF."""
    from firmware_emu.hil.errors import HilError
    from firmware_emu.hil.vehicle import check_elf

    if fw:
        raise RefusedError("--fw changes the firmware twin's parameters; an ELF flies as built")
    try:
        check_elf(Path(args.firmware))
    except HilError as e:
        raise RefusedError(str(e)) from None
