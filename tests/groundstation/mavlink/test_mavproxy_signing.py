"""MAVLink 2 signing end to end: `groundstation --headless … --emulate --mavlink udpin:127.0.0.1:…
--mavlink-key FILE` as a subprocess, MAVProxy (a subprocess, commands on its stdin) through a UDP
relay that records what it sends, and a raw-socket "attacker" without the key.

Shown: MAVProxy without the key cannot arm (nor even hear the vehicle); the attacker's unsigned
arms and position targets reach nothing and it hears nothing back; MAVProxy after `signing
setup PASSPHRASE` (the key file's passphrase) sees the vehicle, arms, disarms, arms and flies;
the attacker's resent copy of MAVProxy's signed arm is refused as replayed; the vehicle (the
emulator's log of what it received) saw exactly MAVProxy's two arms; the ground station's log
names every refusal with its source address, and holds neither the key nor the passphrase
(which MAVProxy's `signing setup` sent over the link in clear). Every wait is
bounded by its own condition."""

from __future__ import annotations

import json
import os
import select
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mav

from groundstation.keys import new_key
from groundstation.mcaplog import read_messages
from groundstation.protocol.messages import Command, CommandKind
from groundstation.protocol.parser import vehicle_decoder
from tests.support.paths import ROOT
from tests.support.processes import Output, free_udp_port, stop

pytestmark = [pytest.mark.e2e, pytest.mark.slow]  # the emulator in real time, MAVProxy

MAVPROXY = Path(sys.executable).with_name("mavproxy.py")
ARMED = mav.MAV_MODE_FLAG_SAFETY_ARMED
FLIGHT = """
wait ready quad1 timeout=40
wait armed quad1 timeout=60              # MAVProxy with the key, and only it
wait disarmed quad1 timeout=30           # MAVProxy's disarm
wait armed quad1 timeout=60              # MAVProxy again (not the replay)
wait mode quad1 goto timeout=30          # MAVProxy's position target
kill quad1
wait motors-off quad1 timeout=2
"""


class Relay:
    """MAVProxy ⇄ relay ⇄ the ground station, datagram for datagram; keeps what MAVProxy sent."""

    def __init__(self, gs_port: int) -> None:
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.back.connect(("127.0.0.1", gs_port))
        self.port = self.front.getsockname()[1]
        self.source = f"udp 127.0.0.1:{self.back.getsockname()[1]}"  # as the station sees it
        self.sent: list[bytes] = []
        self._peer: Any = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.front, self.back], [], [], 0.1)
            for s in ready:
                try:
                    if s is self.front:
                        data, self._peer = self.front.recvfrom(65535)
                        self.sent.append(data)
                        self.back.send(data)
                    else:
                        data = self.back.recv(65535)
                        if self._peer is not None:
                            self.front.sendto(data, self._peer)
                except OSError:
                    pass

    def signed_arms(self) -> list[bytes]:
        """MAVProxy's signed COMMAND_LONG ARM frames so far."""
        out = []
        for d in list(self.sent):
            p = mav.MAVLink(None)
            p.robust_parsing = True
            for m in p.parse_buffer(d) or []:
                if (m.get_type() == "COMMAND_LONG" and m.command == 400 and m.param1 == 1
                        and m.get_msgbuf()[2] & 1):  # fmt: skip
                    out.append(bytes(m.get_msgbuf()))
        return out

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.front.close()
        self.back.close()


class Attacker:
    """A raw socket on this machine without the key: sends frames, watches the heartbeats."""

    def __init__(self, gs_port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.connect(("127.0.0.1", gs_port))
        self.source = f"udp 127.0.0.1:{self.sock.getsockname()[1]}"
        self.enc = mav.MAVLink(None, srcSystem=250, srcComponent=190)
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True

    def send(self, frame: bytes) -> None:
        self.sock.send(frame)

    def arm_and_fly(self) -> None:
        self.send(bytes(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(self.enc)))
        self.send(
            bytes(
                mav.MAVLink_command_long_message(
                    1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0
                ).pack(self.enc)
            )
        )
        self.send(bytes(mav.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, 1, 3576, 0.5, 0, -1.0, 0, 0, 0, 0, 0, 0, 0, 0).pack(self.enc)))  # fmt: skip

    def watch(self, seconds: float, every: float = 0.2, act: Any = None) -> tuple[int, bool]:
        """(heartbeats of system 1 seen, whether any said armed) over `seconds`, calling
        `act()` every `every` seconds."""
        beats, armed = 0, False
        end = time.monotonic() + seconds
        next_act = time.monotonic()
        while (now := time.monotonic()) < end:
            if act is not None and now >= next_act:
                act()
                next_act = now + every
            ready, _, _ = select.select([self.sock], [], [], 0.05)
            if not ready:
                continue
            try:
                data = self.sock.recv(65535)
            except OSError:
                continue
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1:
                    beats += 1
                    armed |= bool(m.base_mode & ARMED)
        return beats, armed

    def close(self) -> None:
        self.sock.close()


def vehicle_arms(emu_log: Path) -> set[int]:
    """Sequence numbers of the ARM commands the vehicle received (the emulator's log)."""
    seqs: set[int] = set()
    dec = vehicle_decoder()
    for m in read_messages(emu_log, ["/quad1/serial/rx"]):
        for c in dec.feed(bytes.fromhex(m.data["hex"])):
            if isinstance(c, Command) and c.kind is CommandKind.ARM:
                seqs.add(c.seq)
    return seqs


def log_text(path: Path) -> str:
    """Everything a log says, decoded (its chunks are compressed: grepping the file is not
    enough), and the file's bytes as latin-1."""
    msgs = [json.dumps(m.data) for m in read_messages(path)]
    return path.read_bytes().decode("latin-1") + "\n".join(msgs)


@pytest.mark.timeout(150)
@pytest.mark.skipif(not MAVPROXY.exists() and shutil.which("mavproxy.py") is None,
                    reason="MAVProxy is not installed (pip install mavproxy)")  # fmt: skip
def test_mavproxy_with_the_key_commands_and_nothing_else_does(tmp_path: Path) -> None:
    keyfile, key = new_key("mavlink", tmp_path / "keys")
    assert key.passphrase is not None
    gs_port = free_udp_port()
    script = tmp_path / "signed.flight"
    script.write_text(FLIGHT)
    gs_cmd = [sys.executable, "-m", "groundstation", "--headless", str(script), "--emulate",
              "--vehicles", "1", "--calibration-s", "1", "--log", str(tmp_path / "gs.mcap"),
              "--scheduling", "normal", "--mavlink", f"udpin:127.0.0.1:{gs_port}",
              "--mavlink-key", str(keyfile)]  # fmt: skip
    gs = subprocess.Popen(gs_cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
    gso = Output(gs)
    relay = Relay(gs_port)
    attacker = Attacker(gs_port)
    exe = str(MAVPROXY) if MAVPROXY.exists() else str(shutil.which("mavproxy.py"))
    mp = subprocess.Popen(
        [sys.executable, exe, f"--master=udpout:127.0.0.1:{relay.port}", "--nowait",
         "--default-modules=cmdlong,arm,message,mode,signing", f"--state-basedir={tmp_path}"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        cwd=tmp_path, env={**os.environ, "PYTHONUNBUFFERED": "1", "HOME": str(tmp_path)},
    )  # fmt: skip
    mpo = Output(mp)

    def say(cmd: str) -> int:
        mark = mpo.mark()
        assert mp.stdin is not None
        mp.stdin.write(cmd + "\n")
        mp.stdin.flush()
        return mark

    def arm_signed() -> None:
        for _ in range(10):  # until the vehicle accepts (it may still be settling)
            m = say("arm throttle")
            r = mpo.expect(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: (\w+)", 10, since=m)
            if r.group(1) == "ACCEPTED":
                return
            time.sleep(0.5)
        raise AssertionError(mpo.text()[-3000:])

    try:
        gso.expect(r"wait ready quad1 timeout=40: after", timeout=60)
        # -- without the key: MAVProxy's arm gets no answer, the attacker's reach nothing, and
        # neither hears the vehicle (a udpin bridge with signing answers only who passed it)
        mpo.expect(r"MAV>", timeout=30)
        say("set target_system 1")
        m = say("arm throttle")
        beats, armed = attacker.watch(3.0, act=attacker.arm_and_fly)
        assert beats == 0 and not armed, (beats, armed)
        assert mpo.count(r"Got COMMAND_ACK|Detected vehicle", since=0) == 0, mpo.text()[-2000:]
        assert gso.count(r"wait armed quad1 timeout=60: after") == 0
        # -- MAVProxy with the key file's passphrase: sees the vehicle, arms, disarms ---------
        m = say(f"signing setup {key.passphrase}")
        mpo.expect(r"Setup signing key", timeout=10, since=m)
        mpo.expect(r"Detected vehicle 1:1 on link", timeout=15, since=m)
        arm_signed()
        gso.expect(r"wait armed quad1 timeout=60: after", timeout=15)
        captured = relay.signed_arms()
        assert captured, "the relay saw no signed ARM from MAVProxy"
        m = say("disarm")
        mpo.expect(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", timeout=10, since=m)
        gso.expect(r"wait disarmed quad1 timeout=30: after", timeout=15)
        # -- the attacker resends MAVProxy's signed arm, byte for byte: refused ------------
        m = mpo.mark()
        attacker.watch(3.0, every=0.5, act=lambda: attacker.send(captured[-1]))
        assert mpo.count(r"AP: quad1: armed|ARMED", since=m) == 0, mpo.text()[-2000:]
        assert mpo.count(r"link 1 down", since=m) == 0  # MAVProxy heard the vehicle meanwhile
        assert gso.count(r"wait armed quad1 timeout=60: after") == 1
        # -- MAVProxy arms again and flies a position target ---------------------------------
        arm_signed()
        m = say("message SET_POSITION_TARGET_LOCAL_NED 0 1 1 1 3576 0.3 0 -0.8 0 0 0 0 0 0 0 0")
        mpo.expect(r"AP: quad1 flying to \(0\.30, -?0\.00, 0\.80\) m", timeout=10, since=m)
        status = stop(gs, timeout=40)
        assert status == 0 and "PASSED" in gso.text(), gso.text()[-4000:]
    finally:
        stop(gs, timeout=0.1)
        if mp.poll() is None and mp.stdin is not None:
            try:
                mp.stdin.write("exit\n")
                mp.stdin.flush()
            except OSError:
                pass
        stop(mp, timeout=5)
        relay.close()
        attacker.close()
    # -- the vehicle received exactly MAVProxy's two arms ---------------------------------
    assert len(vehicle_arms(tmp_path / "gs-emu.mcap")) == 2
    # -- the station's log: each refusal with its source; no key, no passphrase ------------
    events = [m.data["message"] for m in read_messages(tmp_path / "gs.mcap", ["/events"])]
    text = "\n".join(events)
    print("\n".join(e for e in events if e.startswith("mavlink:")))
    assert f"signing required (key {key.secret.fingerprint})" in text
    assert any("COMPONENT_ARM_DISARM" in e and "refused: unsigned" in e
               and attacker.source in e for e in events)  # fmt: skip
    assert any("SET_POSITION_TARGET_LOCAL_NED" in e and "refused: unsigned" in e
               and attacker.source in e for e in events)  # fmt: skip
    assert any("refused: replayed" in e and attacker.source in e for e in events)
    assert any("refused: unsigned" in e and relay.source in e for e in events)  # before the key
    assert any("SETUP_SIGNING" in e and "refused" in e for e in events)
    assert sum(e.startswith("mavlink: arm quad1 accepted") and relay.source in e
               for e in events) == 2  # fmt: skip
    assert not any(e.startswith("mavlink: HEARTBEAT") for e in events)  # counted, not lines
    assert any("HEARTBEAT refused unsigned ×" in e and attacker.source in e for e in events)
    secrets = (key.secret.reveal().hex(), key.passphrase, key.secret.reveal().hex().upper())
    raw = key.secret.reveal()
    for path in (tmp_path / "gs.mcap", tmp_path / "gs-emu.mcap"):
        seen = log_text(path)
        assert not any(s in seen for s in secrets), path
        assert raw.decode("latin-1") not in seen, path
        assert json.dumps(list(raw))[1:-1] not in seen, path  # SETUP_SIGNING's array form
    assert not any(s in gso.text() for s in secrets)
