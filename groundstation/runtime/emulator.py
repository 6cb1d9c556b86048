"""`firmware-emu serve` as a subprocess: start it on ptys, learn its ports, stop or restart it.

The emulator prints, then "ready"::

    quad1 /dev/pts/7 -> /tmp/…/links/quad1
    mocap udp://127.0.0.1:14560 (MAVLink ATT_POS_MOCAP)
    log logs/emu-….mcap

The ground station connects to the stable symlink (…/links/quad1), not to /dev/pts/7: a
restarted emulator makes a new pty behind the same symlink, and `groundstation.runtime.links`
reopens the path by itself. The ground station never imports firmware_emu; it runs it.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from groundstation.runtime.errors import EmulatorError
from groundstation.runtime.loop import EMULATOR_RT_PRIORITY
from groundstation.runtime.shell import RuntimeOptions
from groundstation.runtime.vehicle import VehiclePort
from groundstation.station.config import default_vehicles

DEFAULT_CALIBRATION_S = 5.0  # demos: the IMU's real 40 s settling shortened to 5 s


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    with contextlib.suppress(Exception):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


@dataclass
class EmulatorOptions:
    vehicles: int = 2
    calibration_s: float = DEFAULT_CALIBRATION_S
    protocol: str = "v2"
    link: str = "node-to-node"  # firmware-emu link preset
    link_dir: Path | None = None  # default: a fresh temporary directory
    mocap_port: int | None = None  # default: a free port
    log: Path | None = None  # default: logs/emu-….mcap (the emulator's choice)
    seed: int = 0
    realtime: bool = True  # SCHED_FIFO if permitted (else normal scheduling)
    couple: str | None = None  # "UPPER:LOWER": these two carry the coupling assembly
    firmware: Path | None = None  # fly this AVR ELF under simavr (serve --firmware)
    baud: int = 19200  # the vehicles' serial rate (the ground station's --baud) [bit/s]
    faults: list[str] = field(default_factory=list)  # serve --fault specs (checked by `check`)
    radio_keys: dict[str, str] = field(default_factory=dict)  # vehicle → key file (--radio-key)
    extra: list[str] = field(default_factory=list)


class Emulator:
    """One `firmware-emu serve` process (restartable with the same ports and symlinks)."""

    def __init__(self, opts: EmulatorOptions | None = None) -> None:
        self.opts = opts or EmulatorOptions()
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if self.opts.link_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="quadlink-emu-")
            self.opts.link_dir = Path(self._tmp.name) / "links"
        if self.opts.mocap_port is None:
            self.opts.mocap_port = free_udp_port()
        self.proc: subprocess.Popen[str] | None = None
        self.ptys: dict[str, str] = {}  # vehicle → /dev/pts/N (changes on restart)
        self.log_path: Path | None = None
        self.output: list[str] = []
        self.starts = 0
        self._reader: threading.Thread | None = None

    @property
    def link_dir(self) -> Path:
        assert self.opts.link_dir is not None
        return self.opts.link_dir

    @property
    def names(self) -> list[str]:
        return [f"quad{i + 1}" for i in range(self.opts.vehicles)]

    @property
    def ports(self) -> dict[str, str]:
        """vehicle → the stable symlink path to connect to."""
        return {n: str(self.link_dir / n) for n in self.names}

    @property
    def mocap_url(self) -> str:
        return f"udp://127.0.0.1:{self.opts.mocap_port}"

    def runtime_options(
        self, log_path: str | Path, *, ports: Mapping[str, str] | None = None, **more: Any
    ) -> RuntimeOptions:
        """A ground-station runtime for these vehicles: each one's default config, a link to
        its port (or to ``ports[name]``, e.g. a relay in between), this motion capture;
        ``more``: further `RuntimeOptions` fields (settings, pair, ...)."""
        urls = {**self.ports, **(ports or {})}
        return RuntimeOptions(
            vehicles=default_vehicles(len(self.names)),
            links=tuple(VehiclePort(n, urls[n]) for n in self.names),
            mocap_url=self.mocap_url,
            log_path=str(log_path),
            **more,
        )

    def command(self) -> list[str]:
        o = self.opts
        cmd = [sys.executable, "-m", "firmware_emu", "serve",
               "--vehicles", str(o.vehicles), "--calibration-s", f"{o.calibration_s:g}",
               "--protocol", o.protocol, "--link", o.link, "--link-dir", str(self.link_dir),
               "--mocap-port", str(o.mocap_port), "--seed", str(o.seed),
               "--baud", str(o.baud)]  # fmt: skip
        log = o.log
        if log is not None and self.starts > 0:  # a restart must not overwrite the first log
            log = log.with_name(f"{log.stem}-{self.starts + 1}{log.suffix}")
        if log is not None:
            cmd += ["--log", str(log)]
        if o.couple is not None:
            cmd += ["--couple", o.couple]
        if o.firmware is not None:
            cmd += ["--firmware", str(o.firmware)]
        for f in o.faults:
            cmd += ["--fault", f]
        for name, path in o.radio_keys.items():
            cmd += ["--radio-key", f"{name}={path}"]
        return cmd + list(o.extra)

    def check(self, timeout: float = 60.0) -> dict[str, list[str]]:
        """`serve --check`: the emulator checks these options and faults and starts nothing.
        Per vehicle, the faults it will apply, described ("outage 30+3 s"); EmulatorError with
        its refusal (what is wrong, where) if it would not start."""
        p = subprocess.run([*self.command(), "--check"], capture_output=True, text=True,
                           timeout=timeout, stdin=subprocess.DEVNULL)  # fmt: skip
        if p.returncode != 0:
            why = p.stderr.strip() or p.stdout.strip()
            raise EmulatorError(why.removeprefix("firmware-emu serve: "))
        faults: dict[str, list[str]] = {}
        for line in p.stdout.splitlines():
            head, sep, text = line.partition(": ")
            if sep and head.startswith("fault "):
                faults.setdefault(head.removeprefix("fault "), []).append(text)
        return faults

    def start(self, timeout: float = 30.0) -> None:
        """Start and wait for "ready"; EmulatorError with its output if it does not come."""
        if self.running:
            raise EmulatorError("emulator already running")
        self.ptys.clear()
        self.proc = subprocess.Popen(
            self.command(),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            text=True,
            start_new_session=True,  # the terminal's Ctrl-C is ours to handle
            preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
        )
        self.starts += 1
        assert self.proc.stdout is not None
        end = time.monotonic() + timeout
        ready = False
        out = self.proc.stdout
        while time.monotonic() < end:
            line = out.readline()
            if not line:
                break
            line = line.strip()
            self.output.append(line)
            parts = line.split()
            if line == "ready":
                ready = True
                break
            if len(parts) >= 2 and parts[0] in self.names:
                self.ptys[parts[0]] = parts[1]
            elif parts and parts[0] == "log" and len(parts) >= 2:
                self.log_path = Path(parts[1])
        if not ready:
            self.stop()
            tail = "\n".join(self.output[-20:])
            raise EmulatorError(f"firmware-emu serve did not get ready:\n{tail}")
        if self.opts.realtime:
            # The emulated vehicles keep their 200 Hz pace on a busy machine. Raised only now,
            # after start-up: a process importing numpy at FIFO priority would hold a CPU for a
            # second and trip the kernel's RT throttling, stalling every RT task on that CPU.
            with contextlib.suppress(Exception):
                os.sched_setscheduler(
                    self.proc.pid, os.SCHED_FIFO, os.sched_param(EMULATOR_RT_PRIORITY)
                )
        self._reader = threading.Thread(target=self._drain, args=(out,), daemon=True)
        self._reader.start()

    def _drain(self, out: object) -> None:
        for line in out:  # type: ignore[attr-defined]
            self.output.append(str(line).rstrip())
            if len(self.output) > 500:
                del self.output[:100]

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout: float = 15.0) -> int | None:
        """SIGTERM (the emulator closes its log), SIGKILL if it does not stop in time."""
        p = self.proc
        if p is None:
            return None
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
        if self._reader is not None:
            self._reader.join(2.0)
        return p.returncode

    def kill(self) -> None:
        """SIGKILL: the fault case (ptys vanish, symlinks are left dangling, log cut)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)

    def restart(self, timeout: float = 30.0) -> None:
        if self.running:
            self.stop()
        self.start(timeout)

    def close(self) -> None:
        self.stop()
        if self._tmp is not None:
            with contextlib.suppress(OSError):
                self._tmp.cleanup()

    def __enter__(self) -> Emulator:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
