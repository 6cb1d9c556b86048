"""Faults in real time, the runtime in its own process against the real emulator subprocess.

1. The emulator is killed (SIGKILL) mid-flight and restarted: the link is lost, the runtime
   reopens the same symlink (a new pty behind it) by itself, sees the fresh vehicle (its
   failsafe stage and calibration), idles the station, flies again; the log has no gap.
2. The radio drops out for 2.5 s (the link runs through a TCP relay that the test cuts): the
   vehicle runs its link-loss failsafe, and on reconnection the runtime shows the stage it
   reached (MOTORS_OFF) and idles the station.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import selectors
import socket
import threading
from pathlib import Path

import pytest

from groundstation.headless.run import run_script
from groundstation.headless.script import parse_script
from groundstation.mcaplog.reader import read_messages, summary
from groundstation.runtime.emulator import Emulator, EmulatorOptions, free_udp_port
from groundstation.runtime.process import RuntimeProcess

# the runtime and the emulator in real time, faults injected
pytestmark = [pytest.mark.e2e, pytest.mark.slow]

RESTART = """
wait ready quad1 timeout=30
arm quad1
goto quad1 0 0 1
wait reached quad1 tol=0.2 for=0.5 timeout=20
emulator kill                          # mid-flight
wait link quad1 lost timeout=3
sleep 1
emulator restart                       # a new pty behind the same symlink
wait link quad1 connected timeout=3
wait mode quad1 idle timeout=3         # the vehicle rebooted unarmed: station idle
wait failsafe quad1 NONE timeout=3     # the fresh boot's failsafe stage, once it reports
wait ready quad1 timeout=30
arm quad1
goto quad1 0.5 0 0.8
wait reached quad1 tol=0.2 timeout=20
land quad1
wait landed quad1 timeout=15
"""


def _times(log: Path, topic: str) -> list[float]:
    return [m.log_time_ns / 1e9 for m in read_messages(log, [topic])]


def _events(log: Path) -> list[tuple[float, str]]:
    return [(m.log_time_ns / 1e9, m.data["message"]) for m in read_messages(log, ["/events"])]


@pytest.mark.timeout(150)
def test_emulator_killed_mid_flight_and_restarted(tmp_path: Path) -> None:
    emu = Emulator(EmulatorOptions(vehicles=1, calibration_s=1.0, log=tmp_path / "emu.mcap"))
    emu.start()
    log = tmp_path / "gs.mcap"
    client = RuntimeProcess(emu.runtime_options(log))
    lines: list[str] = []
    try:
        res = run_script(parse_script(RESTART, "restart"), client, emu, out=lines.append)
        summ = client.stop()
    finally:
        client.stop()
        emu.close()
    text = "\n".join(lines)
    assert res.ok, text
    assert summ is not None and summ.error is None and summ.reconnects == {"quad1": 1}
    assert emu.starts == 2
    # idle either because the fresh boot reported itself disarmed, or (when the restarted
    # emulator's motion capture came back before the port reopened) because it was seen landed
    assert ("vehicle not armed" in text and "station idle" in text) or "land -> idle" in text
    # -- the log: complete, no gap in the decisions, and no gap longer than the outage ---
    s = summary(log)
    assert s.complete
    ev = _events(log)
    t_lost = next(t for t, m in ev if "link lost" in m)
    t_up = next(t for t, m in ev if "link up again" in m)
    outage = t_up - t_lost
    assert 1.0 < outage < 5.0
    assert any("telemetry: calibrating" in m and t > t_up for t, m in ev)  # the fresh boot
    station = _times(log, "/quad1/station")
    assert max(b - a for a, b in itertools.pairwise(station)) < 0.5  # ticking all along
    # the bytes stop only for the outage: the loss is seen at once (the pty hangs up), the
    # fresh boot talks soon after the reopen (its process start is in there, hence the slack),
    # and outside the outage they never pause
    rx = _times(log, "/quad1/serial/rx")
    last_before = max(t for t in rx if t <= t_lost)
    first_after = min(t for t in rx if t >= t_up)
    assert t_lost - last_before < 0.5
    assert first_after - t_up < 2.0
    flying = [(a, b) for a, b in itertools.pairwise(rx) if b <= last_before or a >= first_after]
    assert max(b - a for a, b in flying) < 0.5
    every = sorted(m.log_time_ns for m in read_messages(log))
    assert max(b - a for a, b in itertools.pairwise(every)) / 1e9 < outage


class Relay:
    """A radio that can go out of range: TCP (the runtime's socket:// link) ↔ the pty.

    Out of range (`kill`), the TCP side is closed and refused, and bytes from the vehicle are
    read and dropped, as an out-of-range XBee loses them. `restart` comes back in range.
    """

    def __init__(self, pty_path: str) -> None:
        self.fd = os.open(pty_path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        self.port = free_udp_port()  # any free number; TCP and UDP spaces are separate
        self.srv: socket.socket | None = None
        self.client: socket.socket | None = None
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self._listen()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _listen(self) -> None:
        srv = socket.socket()
        srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        srv.bind(("127.0.0.1", self.port))
        srv.listen(1)
        srv.setblocking(False)
        self.srv = srv

    @property
    def url(self) -> str:
        return f"socket://127.0.0.1:{self.port}"

    def _run(self) -> None:
        sel = selectors.DefaultSelector()
        while not self.stop.is_set():
            with self.lock:
                socks = [s for s in (self.srv, self.client) if s is not None]
                for s in socks:
                    with contextlib.suppress(KeyError, ValueError):
                        sel.register(s, selectors.EVENT_READ)
                sel.register(self.fd, selectors.EVENT_READ)
            for key, _ in sel.select(0.01):
                with self.lock:
                    obj = key.fileobj
                    if obj is self.fd:
                        with contextlib.suppress(BlockingIOError, OSError):
                            data = os.read(self.fd, 4096)
                            if self.client is not None:
                                with contextlib.suppress(OSError):
                                    self.client.sendall(data)
                    elif obj is self.srv and self.srv is not None:
                        with contextlib.suppress(BlockingIOError):
                            c, _ = self.srv.accept()
                            c.setblocking(True)
                            self.client = c
                    elif obj is self.client and self.client is not None:
                        data = b""
                        with contextlib.suppress(OSError):
                            data = self.client.recv(4096)
                        if data:
                            with contextlib.suppress(BlockingIOError, OSError):
                                os.write(self.fd, data)
                        else:
                            self.client.close()
                            self.client = None
            for key in list(sel.get_map().values()):
                sel.unregister(key.fileobj)

    def kill(self) -> None:
        with self.lock:
            for s in (self.client, self.srv):
                if s is not None:
                    s.close()
            self.client = self.srv = None

    def restart(self) -> None:
        with self.lock:
            self._listen()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(2.0)
        self.kill()
        os.close(self.fd)


OUTAGE = """
wait ready quad1 timeout=30
arm quad1
goto quad1 0 0 1
wait reached quad1 tol=0.2 for=0.5 timeout=20
emulator kill                          # the radio goes out of range
wait link quad1 lost timeout=3
sleep 2.5                              # > 2 s: the vehicle's failsafe ends in motors off
emulator restart                       # back in range
wait link quad1 connected timeout=3
wait failsafe quad1 MOTORS_OFF timeout=2
wait mode quad1 idle timeout=2
check disarmed quad1
"""


@pytest.mark.timeout(120)
def test_radio_outage_shows_the_vehicles_failsafe_stage_on_reconnect(tmp_path: Path) -> None:
    emu = Emulator(EmulatorOptions(vehicles=1, calibration_s=1.0, log=tmp_path / "emu.mcap"))
    emu.start()
    relay = Relay(emu.ports["quad1"])
    log = tmp_path / "gs.mcap"
    client = RuntimeProcess(emu.runtime_options(log, ports={"quad1": relay.url}))
    lines: list[str] = []
    try:
        res = run_script(parse_script(OUTAGE, "outage"), client, relay, out=lines.append)
        client.stop()
    finally:
        client.stop()
        relay.close()
        emu.close()
    text = "\n".join(lines)
    assert res.ok, text
    assert "failsafe MOTORS_OFF" in text
    # the vehicle's own log: it went level-and-descend at 0.5 s, motors off at 2 s, and fell
    stages = [m.data["failsafe_stage"] for m in read_messages(tmp_path / "emu.mcap",
                                                               ["/quad1/autopilot"])]  # fmt: skip
    names = [str(s).lower() for s in stages]
    assert names.index("level_descend") < names.index("motors_off")
    z = [m.data["position"]["z"] for m in read_messages(tmp_path / "emu.mcap",
                                                         ["/quad1/truth/state"])]  # fmt: skip
    assert max(z) > 0.8 and z[-1] < 0.05
