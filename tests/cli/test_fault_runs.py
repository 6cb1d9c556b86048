"""`--fault` from the command line, one real run per command (issue 15), each showing its faults
take effect and are recorded in the log's metadata:

- `firmware-emu serve`: an outage stops quad1's serial bytes (the log's `serial/tx`) and not
  quad2's; a mocap dropout stops quad2's ATT_POS_MOCAP frames (read off the UDP port); a restart
  re-executes serve, which writes a second log with the run's offset;
- `firmware-emu sim`: the firmware twin's received bytes (`fw/trace`) stop during an outage, and
  a 20 % loss is measured within statistical bounds;
- `groundstation --emulate --fault`: the station's own log (`serial/rx`) has a gap on quad1 as
  long as the outage, quad2 none; the faults are printed and in the emulator's log.
"""

from __future__ import annotations

import itertools
import json
import math
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from groundstation.cli.logs import logged_faults
from groundstation.mcaplog.reader import read_messages, read_metadata
from groundstation.mocap.mavlink import MocapDecoder
from groundstation.protocol import v2
from groundstation.protocol.messages import Setpoint
from tests.support.paths import ROOT

pytestmark = pytest.mark.slow  # real-time emulator runs, subprocesses
BIN = Path(sys.executable).parent


def _times(path: Path, topic: str) -> list[float]:
    return [m.log_time_ns / 1e9 for m in read_messages(path, [topic]) if m.data.get("n", 1)]


def _within(ts: list[float], a: float, b: float) -> int:
    return sum(a <= t < b for t in ts)


def test_serve_outage_mocap_dropout_and_restart(tmp_path: Path) -> None:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    frames: list[tuple[int, float]] = []  # (system id, emulator time)
    done = threading.Event()

    def listen() -> None:
        dec = MocapDecoder()
        while not done.is_set():
            try:
                data = sock.recv(4096)
            except TimeoutError:
                continue
            frames.extend((sysid, f.t) for sysid, f in dec.feed(data))

    th = threading.Thread(target=listen, daemon=True)
    th.start()
    log = tmp_path / "emu.mcap"
    cmd = [str(BIN / "firmware-emu"), "serve", "--vehicles", "2", "--calibration-s", "1",
           "--duration", "5", "--link-dir", str(tmp_path / "links"), "--log", str(log),
           "--mocap-port", str(sock.getsockname()[1]),
           "--fault", "outage@1.5s+1s:quad1", "--fault", "mocap-dropout@1s+0.6s:quad2",
           "--fault", "restart@3s"]  # fmt: skip
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=ROOT)
    finally:
        done.set()
        th.join(2)
        sock.close()
    assert p.returncode == 0, p.stdout + p.stderr
    assert "fault quad1: outage 1.5+1 s" in p.stdout and "fault: emulator restart" in p.stdout
    # the outage: quad1's bytes stop (a packet whose air time began before it still lands)
    tx1, tx2 = _times(log, "/quad1/serial/tx"), _times(log, "/quad2/serial/tx")
    assert _within(tx1, 1.56, 2.5) == 0
    assert _within(tx1, 1.0, 1.5) > 3 and _within(tx1, 2.56, 3.0) > 3
    assert _within(tx2, 1.56, 2.5) > 10
    # the mocap dropout: quad2's body unseen (the first process's frames: before time goes back)
    first = frames[: next((i for i in range(1, len(frames)) if frames[i][1] < frames[i - 1][1]
                           - 1.0), len(frames))]  # fmt: skip
    q2 = [t for sysid, t in first if sysid == 2]
    q1 = [t for sysid, t in first if sysid == 1]
    assert _within(q2, 1.0, 1.6) == 0
    assert _within(q2, 0.5, 1.0) > 20 and _within(q2, 1.7, 2.9) > 50
    assert _within(q1, 1.0, 1.6) > 30
    # the restart: serve re-executed itself, the second log carries on from 3 s
    meta = read_metadata(log)
    assert meta["faults"] == "outage@1.5s+1s:quad1 mocap-dropout@1s+0.6s:quad2 restart@3s"
    assert meta["restarts"] == "0"
    second = tmp_path / "emu-restart1.mcap"
    meta2 = read_metadata(second)
    assert meta2["restarts"] == "1" and abs(float(meta2["fault_offset_s"]) - 3.0) < 0.1
    t2 = _times(second, "/quad1/serial/tx")
    assert t2 and max(t2) > 1.5  # it ran its remaining ~2 s
    assert logged_faults([log]) == {  # what `groundstation replay` shows in the link panels
        "quad1": ["outage 1.5+1 s", "restart at 3 s"],
        "quad2": ["mocap dropout 1+0.6 s", "restart at 3 s"],
    }
    events = [m.data["message"] for m in read_messages(log, ["/events"])]
    assert "fault: quad1 outage begins" in events and "fault: quad2 mocap dropout ends" in events


def test_sim_outage_and_loss(tmp_path: Path) -> None:
    out = tmp_path / "hover.mcap"
    cmd = [str(BIN / "firmware-emu"), "sim", "hover", "--calibration-s", "1", "--quiet",
           "--duration", "12", "--out", str(out), "--fault", "outage@5s+1s", "--fault",
           "loss=20%"]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=180, cwd=ROOT)
    assert p.returncode in (0, 1), p.stdout + p.stderr  # 1: the hover under 20 % loss may fail
    meta = read_metadata(out)
    assert meta["faults"] == "outage@5s+1s loss=20%" and meta["fault_seed"] == "0"
    rx: dict[float, int] = {}
    for m in read_messages(out, ["/quad1/fw/trace"]):
        t = m.log_time_ns / 1e9
        rx[t] = len(bytes.fromhex(m.data["rx"]))
    assert sum(n for t, n in rx.items() if 5.04 <= t < 6.0) == 0  # the outage (+ latency)
    # 20 Hz set points of one frame each (one RF packet); after the outage, 20 % lost
    frame = len(v2.encode(Setpoint(0.0, 0.0, 0.0, 1500.0, 0.0, seq=1)))
    window = [n for t, n in rx.items() if 6.2 <= t < 13.0]
    sent = round(6.8 * 20)
    got = sum(window) / frame
    lost = 1 - got / sent
    sigma = math.sqrt(0.2 * 0.8 / sent)
    assert abs(lost - 0.2) < 4.5 * sigma, (lost, sent)


def test_sim_faults_for_one_vehicle_and_a_mocap_dropout(tmp_path: Path) -> None:
    """Lockstep: an outage on quad2 only (quad1's link untouched) and quad1's body unseen by
    motion capture for 1 s (SimConfig.links, SimConfig.mocap_hidden)."""
    out = tmp_path / "two.mcap"
    cmd = [str(BIN / "firmware-emu"), "sim", "two-vehicles", "--calibration-s", "1", "--quiet",
           "--duration", "8", "--out", str(out), "--fault", "outage@4s+1s:quad2",
           "--fault", "mocap-dropout@5s+1s:quad1"]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=180, cwd=ROOT)
    assert p.returncode in (0, 1), p.stdout + p.stderr
    rx = {v: {m.log_time_ns / 1e9: len(bytes.fromhex(m.data["rx"]))
              for m in read_messages(out, [f"/{v}/fw/trace"])}
          for v in ("quad1", "quad2")}  # fmt: skip
    assert sum(n for t, n in rx["quad2"].items() if 4.04 <= t < 5.0) == 0  # its outage
    assert sum(n for t, n in rx["quad1"].items() if 4.04 <= t < 5.0) > 0  # not quad1's
    seen = {v: [m.log_time_ns / 1e9 for m in read_messages(out, [f"/{v}/mocap/pose"])]
            for v in ("quad1", "quad2")}  # fmt: skip
    assert not [t for t in seen["quad1"] if 5.0 < t < 6.0]  # quad1 unseen in its dropout
    assert [t for t in seen["quad2"] if 5.0 < t < 6.0]  # quad2 still seen
    # the lockstep station does what the live one does (station.dropout): hold after 0.2 s,
    # land with its set points stopped after 0.3 s, resume them once the body is seen again
    sp = [m.log_time_ns / 1e9 for m in read_messages(out, ["/quad1/setpoint"])]
    assert [t for t in sp if 5.0 < t < 5.3] and not [t for t in sp if 5.35 < t < 6.0]
    assert [t for t in sp if 6.0 < t < 6.2]
    events = [str(m.data.get("message")) for m in read_messages(out, ["/events"])]
    said = [e for e in events if e.startswith("quad1: motion capture")]
    assert len(said) == 3, said
    assert "lost for" in said[0] and said[0].endswith(": holding")
    assert said[1].endswith("landing; set points stopped")
    assert said[2] == "quad1: motion capture back, set points resumed"


def test_groundstation_emulate_with_an_outage(tmp_path: Path) -> None:
    script = tmp_path / "watch.flight"
    script.write_text("wait ready * timeout=60\nsleep 6\n")
    log = tmp_path / "gs.mcap"
    cmd = [str(BIN / "groundstation"), "--headless", str(script), "--emulate", "--vehicles", "2",
           "--calibration-s", "1", "--log", str(log), "--scheduling", "normal",
           "--fault", "outage@3s+1.5s:quad1", "--fault", "ber=1e-5"]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=180, cwd=ROOT)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "faults: quad1: outage 3+1.5 s, ber 1e-05; quad2: ber 1e-05" in p.stdout
    gaps = {}
    for name in ("quad1", "quad2"):
        ts = _times(log, f"/{name}/serial/rx")
        assert len(ts) > 50, name
        gaps[name] = max(b - a for a, b in itertools.pairwise(ts))
    assert 1.3 < gaps["quad1"] < 2.2, gaps  # the outage, seen by the station
    assert gaps["quad2"] < 0.6, gaps
    meta = read_metadata(tmp_path / "gs-emu.mcap")
    assert json.dumps(meta["faults"]) == json.dumps("outage@3s+1.5s:quad1 ber=1e-5")
    gs_meta = read_metadata(tmp_path / "gs.mcap")  # the station's own log records them too
    assert gs_meta["faults"] == "outage@3s+1.5s:quad1 ber=1e-5"
    assert "outage 3+1.5 s" in json.loads(gs_meta["fault_lines"])["quad1"]
