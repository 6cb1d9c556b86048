"""The command line's checks of what it is given, before anything starts: `UsageError` if not.

Ports, outputs, numbers and input logs; the NAME=VALUE lists (`--port`, `--protocol`,
`--mocap-id`) and the motion-capture URL of a flight.

Each says what is wrong and what to do. Cheap (no heavy import): the ports, files and numbers
of a command line are checked here before the emulator, the runtime or a TUI exists.
"""

from __future__ import annotations

import math
import os
import stat
from collections.abc import Sequence
from pathlib import Path

from groundstation.cli.errors import UsageError


def check_port(name: str, url: str) -> None:
    """A vehicle's `--port`: a URL (socket://, loop://, …: pyserial opens it) or a serial device
    that exists now (a missing /dev/ttyUSB0 would otherwise show as "connecting" forever)."""
    if "://" in url:
        return
    what = f"--port {name}={url}"
    if os.path.islink(url) and not os.path.exists(url):
        raise UsageError(
            f"{what}: the symlink points to {os.readlink(url)}, which does not exist (is the "
            "emulator that made it still running? start `firmware-emu serve` first)"
        )
    if not os.path.exists(url):
        hint = _serial_devices()
        raise UsageError(
            f"{what}: no such device. Is the radio plugged in? "
            + (f"Serial devices here: {', '.join(hint)}" if hint else "No serial device found")
            + " (or give a URL: socket://HOST:PORT, loop://)"
        )
    mode = os.stat(url).st_mode
    if not stat.S_ISCHR(mode):
        kind = "a directory" if stat.S_ISDIR(mode) else "not a character device"
        raise UsageError(f"{what}: {url} is {kind}, not a serial port (e.g. /dev/ttyUSB0)")


def _serial_devices() -> list[str]:
    dev = Path("/dev")
    found: list[str] = []
    for pattern in ("ttyUSB*", "ttyACM*", "serial/by-id/*"):
        found += sorted(str(p) for p in dev.glob(pattern))
    return found[:8]


def check_new_file(path: Path, what: str) -> None:
    """An output that must not overwrite anything (a flight's log): refuse an existing file or
    a directory; the parent folder is made later."""
    if path.is_dir():
        raise UsageError(f"{what} {path} is a directory; give a file path (e.g. {path}/run.mcap)")
    if path.exists():
        raise UsageError(
            f"{what} {path} already exists; give another path (nothing is overwritten)"
        )
    parent = next((p for p in path.absolute().parents if p.exists()), None)
    if parent is not None and (not parent.is_dir() or not os.access(parent, os.W_OK)):
        raise UsageError(f"{what} {path}: cannot create it under {parent} (not a writable folder)")


def check_output(path: Path, what: str, suffixes: Sequence[str] = ()) -> None:
    """An output that may be replaced (a figure, a layout): not a directory, a known suffix."""
    if path.is_dir():
        raise UsageError(f"{what} {path} is a directory; give a file path")
    if suffixes and path.suffix.lower() not in suffixes:
        raise UsageError(f"{what} {path}: the file name must end in {' or '.join(suffixes)}")


def check_number(value: float | None, what: str, lo: float, hi: float = math.inf) -> None:
    """`value` finite and in [lo, hi] (None: not given, nothing to check)."""
    if value is None:
        return
    if not (math.isfinite(value) and lo <= value <= hi):
        rng = f">= {lo:g}" if hi == math.inf else f"in [{lo:g}, {hi:g}]"
        raise UsageError(f"{what} must be {rng}, got {value:g}")


def check_logs(paths: Sequence[str]) -> None:
    """Every input log exists and is MCAP (a truncated or corrupt MCAP passes: it recovers)."""
    from groundstation.mcaplog.errors import McapLogError
    from groundstation.mcaplog.recover import check_mcap

    for p in paths:
        try:
            check_mcap(p)
        except McapLogError as e:
            raise UsageError(str(e)) from None


def pairs(items: Sequence[str], what: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for it in items:
        name, sep, value = it.partition("=")
        if not sep or not name or not value:
            raise UsageError(f"{what} must look like NAME=VALUE, got {it!r}")
        if name in out:
            raise UsageError(f"{what} names {name} twice ({out[name]!r} and {value!r})")
        out[name] = value
    return out


def protocols(items: Sequence[str], names: Sequence[str]) -> dict[str, str]:
    default = "v2"
    per: dict[str, str] = {}
    for it in items:
        if "=" in it:
            per.update(pairs([it], "--protocol"))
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


def mocap_ids(items: Sequence[str], names: Sequence[str]) -> tuple[dict[int, str], dict[str, str]]:
    """--mocap-id NAME=ID: a number is a MAVLink system id (udp://), anything else a rigid body
    name (libmotioncapture: vicon://, optitrack://, …); (ids → vehicle, bodies → vehicle)."""
    ids: dict[int, str] = {}
    bodies: dict[str, str] = {}
    for n, v in pairs(items, "--mocap-id").items():
        if n not in names:
            raise UsageError(f"--mocap-id {n}={v}: no vehicle {n} (vehicles: {', '.join(names)})")
        if v.isdigit():
            if not 1 <= int(v) <= 255:
                raise UsageError(f"--mocap-id {n}={v}: a MAVLink system id is 1 to 255")
            if int(v) in ids:
                raise UsageError(f"--mocap-id: system id {v} given to {ids[int(v)]} and {n}")
            ids[int(v)] = n
        else:
            bodies[v] = n
    return ids, bodies


def check_mocap_url(url: str) -> None:
    from groundstation.mocap.errors import MocapError
    from groundstation.mocap.libmotioncapture import parse_tracker_url
    from groundstation.mocap.udp import parse_udp_url

    try:
        if url.startswith("udp://"):
            parse_udp_url(url)
        else:
            parse_tracker_url(url)
    except (MocapError, ValueError) as e:  # urlparse's ValueError: a port out of range
        raise UsageError(f"--mocap {url}: {e}") from None
