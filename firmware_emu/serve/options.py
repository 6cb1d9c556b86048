"""What `firmware-emu serve` is asked to do (`ServeOptions`) and the check of it before anything
starts (`check_options`: no port, log or socket exists yet). Pure apart from looking at paths.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from firmware_emu.faults.errors import FaultSpecError
from firmware_emu.faults.parse import parse_faults
from firmware_emu.faults.spec import FaultPlan
from firmware_emu.link.params import PRESETS

if TYPE_CHECKING:
    from groundstation.keys import KeyFile

DEFAULT_MOCAP_PORT = 14560
DEFAULT_LINK_DIR = Path("/tmp/quadlink-emu")


@dataclass
class ServeOptions:
    vehicles: int = 1
    protocol: str = "v2"
    link: str = "node-to-node"
    baud: int = 19200
    devices: list[str] = field(default_factory=list)
    scenario: str | None = None
    calibration_s: float = 40.0
    link_dir: Path = DEFAULT_LINK_DIR
    mocap_host: str = "127.0.0.1"
    mocap_port: int = DEFAULT_MOCAP_PORT
    log: Path | None = None
    seed: int = 0
    duration_s: float | None = None  # stop by itself after this long (tests, benchmarks)
    couple: str | None = None  # "UPPER:LOWER": these two carry the coupling assembly
    # "normal" | "nice" | "fifo": on a loaded machine the loop's late ticks are late wake-ups
    # from sleep (the scheduler runs something else); SCHED_FIFO, where privileges allow,
    # takes the p99 period error from ~3-6 ms to well under 1 ms (benchmarks/serve_loop.py)
    scheduling: str = "normal"
    # what reset every vehicle's MCU before this boot, as its telemetry reports it:
    # "power_on" | "external" | "brown_out" | "watchdog" (emulates a reboot after a hang)
    reset_cause: str = "power_on"
    firmware: Path | None = None  # fly this AVR ELF under simavr instead of the firmware twin
    faults: list[str] = field(default_factory=list)  # --fault specs (firmware_emu.faults.parse)
    # a restart (--fault restart@T) re-executes serve with these: how many restarts so far, and
    # the run's time at the last one (this process's time 0) [s]
    restart_count: int = 0
    restart_offset_s: float = 0.0
    # NAME=KEYFILE: that vehicle takes authenticated v2 frames only (groundstation/keys key
    # files; the twin's FirmwareConfig.radio_key, its counter floor 0 as after provisioning)
    radio_keys: list[str] = field(default_factory=list)


def vehicle_names(opts: ServeOptions) -> list[str]:
    """The vehicles serve will run: the scenario's, or quad1 … quadN."""
    if opts.scenario:
        from firmware_emu.scenarios import get_scenario

        return [v.name for v in get_scenario(opts.scenario).vehicles]
    return [f"quad{i + 1}" for i in range(opts.vehicles)]


def fault_plan(opts: ServeOptions) -> FaultPlan:
    """The run's faults, seeded by its seed, seen from this process's start; FaultSpecError."""
    plan = parse_faults(opts.faults, vehicle_names(opts), seed=opts.seed)
    return plan.shifted(opts.restart_offset_s)


def log_path(opts: ServeOptions, stamp: str) -> Path:
    """The log this process writes: --log (default logs/emu-STAMP.mcap), -restartK after the
    K-th restart."""
    base = opts.log or Path("logs") / f"emu-{stamp}.mcap"
    if opts.restart_count:
        return base.with_name(f"{base.stem}-restart{opts.restart_count}{base.suffix}")
    return base


def restart_argv(opts: ServeOptions, log: Path, at_s: float) -> list[str]:
    """The `firmware-emu serve` command line that carries on after a restart at `at_s` (this
    process's time): the same options, the first log's name, one restart more."""
    o = opts
    argv = ["serve", "--vehicles", str(o.vehicles), "--protocol", o.protocol, "--link", o.link,
            "--baud", str(o.baud), "--calibration-s", repr(o.calibration_s),
            "--link-dir", str(o.link_dir), "--mocap-port", str(o.mocap_port), "--log", str(log),
            "--seed", str(o.seed), "--scheduling", o.scheduling,
            "--restart-count", str(o.restart_count + 1),
            "--restart-offset-s", repr(o.restart_offset_s + at_s)]  # fmt: skip
    for d in o.devices:
        argv += ["--device", d]
    for f in o.faults:
        argv += ["--fault", f]
    for k in o.radio_keys:
        argv += ["--radio-key", k]
    for flag, value in (("--scenario", o.scenario), ("--duration", o.duration_s),
                        ("--couple", o.couple), ("--firmware", o.firmware)):  # fmt: skip
        if value is not None:
            argv += [flag, repr(value) if isinstance(value, float) else str(value)]
    return argv


def check_options(opts: ServeOptions) -> str:
    """What is wrong with ``opts`` and what to do ("" if nothing): checked before any port, log
    or socket exists."""
    if opts.vehicles < 1:
        return f"--vehicles must be 1 or more, got {opts.vehicles}"
    if opts.baud <= 0:
        return f"--baud must be a positive bit rate (e.g. 19200), got {opts.baud}"
    if opts.link not in PRESETS:
        return f"--link must be one of {', '.join(PRESETS)}, got {opts.link!r}"
    if not (math.isfinite(opts.calibration_s) and opts.calibration_s >= 0):
        return f"--calibration-s must be >= 0 s, got {opts.calibration_s:g}"
    if opts.duration_s is not None and not (math.isfinite(opts.duration_s) and opts.duration_s > 0):
        return f"--duration must be > 0 s, got {opts.duration_s:g}"
    if opts.seed < 0:
        return f"--seed must be 0 or more, got {opts.seed}"
    if not 1 <= opts.mocap_port <= 65535:
        return f"--mocap-port must be a UDP port, 1 to 65535, got {opts.mocap_port}"
    for dev in opts.devices:
        if "://" not in dev and not os.path.exists(dev):
            return f"--device {dev}: no such device (is it plugged in? or give a pyserial URL)"
    log = log_path(opts, "")
    if opts.log is not None and log.exists():
        return f"--log {log} already exists; give another path (nothing is overwritten)"
    if opts.link_dir.exists() and not opts.link_dir.is_dir():
        return f"--link-dir {opts.link_dir} is not a folder"
    if opts.scenario is None and opts.vehicles > 255:
        return f"--vehicles {opts.vehicles}: motion capture names bodies 1 to 255"
    try:
        fault_plan(opts)
    except FaultSpecError as e:
        return str(e)
    try:
        radio_keys(opts)
    except ValueError as e:
        return str(e)
    return ""


def radio_keys(opts: ServeOptions) -> dict[str, bytes]:
    """Per vehicle given a ``--radio-key NAME=KEYFILE``, for the firmware twin: its radio key
    (the key file's subkey for that vehicle, `groundstation.protocol.auth.radio_key`), its
    counter floor 0 as after provisioning. Under ``--firmware`` none: the ELF reads its key
    from EEPROM (`radio_eeproms`). ValueError says what is wrong (unknown vehicle, twice, v1,
    or the key file's own refusal)."""
    from groundstation.protocol.auth import radio_key

    keys = _key_files(opts)
    if opts.firmware is not None:
        return {}
    return {name: radio_key(k.secret, name) for name, k in keys.items()}


def radio_eeproms(opts: ServeOptions, now_unix_s: float) -> dict[str, bytes]:
    """Under ``--firmware``, per vehicle given a ``--radio-key``: what its chip's EEPROM holds
    when it boots, as ``groundstation keys provision`` and avrdude would leave it (the key
    record, its counter floor from the key's age at ``now_unix_s``: below any counter the
    ground station, started after, will seal with). ValueError as `radio_keys`."""
    from groundstation.keys.provision import eeprom_image

    keys = _key_files(opts)
    if opts.firmware is None:
        return {}
    return {name: eeprom_image(k, name, now_unix_s)[0] for name, k in keys.items()}


def _key_files(opts: ServeOptions) -> dict[str, KeyFile]:
    if not opts.radio_keys:
        return {}
    from groundstation.keys import KeyFileError, vehicle_keys

    if opts.protocol != "v2":
        raise ValueError("--radio-key needs --protocol v2 (authenticated v2 frames)")
    try:
        return vehicle_keys(opts.radio_keys, vehicle_names(opts))
    except KeyFileError as e:
        raise ValueError(str(e)) from None
