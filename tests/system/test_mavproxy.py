"""The MAVLink bridge against real third-party clients: MAVProxy (a subprocess, commands on its
stdin) and a pymavlink-only listener measuring the message rates, both against
`groundstation --headless … --emulate --vehicles 2 --mavlink udpout:…` as a subprocess.

Every wait is bounded by its own condition and timeout."""

from __future__ import annotations

import collections
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support.paths import ROOT
from tests.support.processes import Output, free_udp_port, stop

pytestmark = pytest.mark.slow  # real-time flights of the emulator, MAVProxy as a subprocess

MAVPROXY = Path(sys.executable).with_name("mavproxy.py")


def start_groundstation(tmp: Path, script: str, url: str) -> subprocess.Popen[str]:
    path = tmp / "mavlink.flight"
    path.write_text(script)
    cmd = [sys.executable, "-m", "groundstation", "--headless", str(path), "--emulate",
           "--vehicles", "2", "--calibration-s", "1", "--log", str(tmp / "gs.mcap"),
           "--scheduling", "normal", "--mavlink", url]  # fmt: skip
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip


# ------------------------------------------------------------------- pymavlink: rates
RATES_SCRIPT = """
wait ready * timeout=40
sleep 12
"""


@pytest.mark.timeout(120)
def test_message_rates_seen_by_a_pymavlink_client(tmp_path: Path) -> None:
    from pymavlink import mavutil

    port = free_udp_port()
    client = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                        dialect="common")  # fmt: skip
    gs = start_groundstation(tmp_path, RATES_SCRIPT, f"udpout:127.0.0.1:{port}")
    out = Output(gs)
    try:
        out.expect(r"wait ready \* timeout=40: after", timeout=60)  # calibrated: telemetry flows
        seen: set[int] = set()
        end = time.monotonic() + 10
        while seen != {1, 2} and time.monotonic() < end:
            m = client.recv_match(type="ATTITUDE", blocking=True, timeout=0.5)
            if m is not None:
                seen.add(m.get_srcSystem())
        assert seen == {1, 2}
        while client.recv_match(blocking=False) is not None:  # what queued before the window
            pass
        counts: collections.Counter[tuple[int, str]] = collections.Counter()
        window = 6.0
        t0 = time.monotonic()
        while (now := time.monotonic()) < t0 + window:
            m = client.recv_match(blocking=True, timeout=t0 + window - now)
            if m is not None:
                counts[(m.get_srcSystem(), m.get_type())] += 1
        rates = {k: v / window for k, v in counts.items()}
        print("measured rates [Hz]:", {f"{s}:{k}": round(r, 2) for (s, k), r in rates.items()})
        for sysid in (1, 2):
            assert 0.6 <= rates[(sysid, "HEARTBEAT")] <= 1.4
            assert 0.6 <= rates[(sysid, "SYS_STATUS")] <= 1.4
            assert 8.5 <= rates[(sysid, "ATTITUDE")] <= 10.7
            assert 8.5 <= rates[(sysid, "LOCAL_POSITION_NED")] <= 10.7
        hb = client.recv_match(type="HEARTBEAT", blocking=True, timeout=3)
        assert hb is not None and hb.type == mavutil.mavlink.MAV_TYPE_QUADROTOR
        assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_GENERIC
        assert hb.get_srcComponent() == mavutil.mavlink.MAV_COMP_ID_AUTOPILOT1
        assert stop(gs, timeout=40) == 0, out.text()[-3000:]
    finally:
        stop(gs, timeout=0.1)
        client.close()


# ------------------------------------------------------------------- MAVProxy
FLIGHT = """
wait ready * timeout=40
wait armed * timeout=60                 # both armed from MAVProxy
wait mode quad1 goto timeout=30         # MAVProxy's position target
wait reached quad1 tol=0.15 for=1 timeout=30
check near quad1 0.5 0.5 1.0 tol=0.2
kill quad1                              # the operator's KILL, with MAVProxy connected
wait motors-off quad1 timeout=1
disarm quad2
wait disarmed * timeout=5
sleep 3                                 # MAVProxy sees it
"""


@pytest.mark.timeout(240)
@pytest.mark.skipif(not MAVPROXY.exists() and shutil.which("mavproxy.py") is None,
                    reason="MAVProxy is not installed (pip install mavproxy)")  # fmt: skip
def test_mavproxy_sees_arms_and_flies_the_vehicles_and_the_operators_kill_wins(
    tmp_path: Path,
) -> None:
    port = free_udp_port()
    exe = str(MAVPROXY) if MAVPROXY.exists() else str(shutil.which("mavproxy.py"))
    mp = subprocess.Popen(
        [sys.executable, exe, f"--master=udpin:127.0.0.1:{port}", "--nowait",
         "--default-modules=cmdlong,arm,message,mode", f"--state-basedir={tmp_path}"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        cwd=tmp_path, env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    mpo = Output(mp)
    gs = start_groundstation(tmp_path, FLIGHT, f"udpout:127.0.0.1:{port}")
    gso = Output(gs)

    def say(cmd: str) -> int:
        mark = mpo.mark()
        assert mp.stdin is not None
        mp.stdin.write(cmd + "\n")
        mp.stdin.flush()
        return mark

    try:
        # it lists both vehicles (one MAVLink system each)
        mpo.expect(r"Detected vehicle 1:1 on link", timeout=60)
        mpo.expect(r"Detected vehicle 2:1 on link", timeout=10)
        mpo.expect(r"online system 1", timeout=10)
        # quad1 ready: the calibration's end, or (a loaded machine's slow start) a first
        # telemetry that is already disarmed, with no transition to announce. (Texts of the
        # active vehicle only: MAVProxy shows no other system's STATUSTEXT.)
        mpo.expect(r"AP: quad1: (calibrated, ready to arm|telemetry: disarmed)", timeout=40)

        def arm() -> None:  # until the vehicle accepts (quad2 may still be calibrating)
            for _ in range(10):
                m = say("arm throttle")
                r = mpo.expect(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: (\w+)", 10, since=m)
                if r.group(1) == "ACCEPTED":
                    mpo.expect(r"AP: quad\d: armed", timeout=5, since=m)  # its heartbeat too
                    return
                time.sleep(0.5)
            raise AssertionError(mpo.text()[-3000:])

        # arm both from MAVProxy: the runtime validates, the vehicle acknowledges
        arm()
        m = say("vehicle 2")
        mpo.expect(r"Set vehicle 2", timeout=5, since=m)
        arm()
        gso.expect(r"wait armed \* timeout=60: after", timeout=10)  # the runtime: both armed
        m = say("vehicle 1")
        mpo.expect(r"Set vehicle 1", timeout=5, since=m)
        # a target outside the geofence: refused, the reason in STATUSTEXT
        m = say("message SET_POSITION_TARGET_LOCAL_NED 0 1 1 1 3576 9.0 0 -1.0 0 0 0 0 0 0 0 0")
        mpo.expect(r"AP: refused: .*quad1.*outside the geofence", timeout=10, since=m)
        # a position target (NED 0.5, -0.5, -1.0 = ours 0.5, 0.5, 1.0): flown there
        m = say("message SET_POSITION_TARGET_LOCAL_NED 0 1 1 1 3576 0.5 -0.5 -1.0 0 0 0 0 0 0 0 0")
        mpo.expect(r"AP: quad1 flying to \(0\.50, 0\.50, 1\.00\) m", timeout=10, since=m)
        gso.expect(r"wait reached quad1 .*: after", timeout=40)
        gso.expect(r"check near quad1 .*", timeout=5)
        # the flight script's KILL stops the vehicle while MAVProxy is connected; MAVProxy
        # hears it (STATUSTEXT) and sees the vehicle disarmed
        gso.expect(r"wait motors-off quad1 timeout=1: after", timeout=10)
        mark = mpo.mark()
        mpo.expect(r"AP: KILL quad1|DISARMED", timeout=10, since=0)
        m = say("arm throttle")  # a client cannot re-arm what the operator killed
        mpo.expect(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: DENIED", timeout=10, since=m)
        mpo.expect(r"killed by the operator", timeout=5, since=m)
        assert mark >= 0
        status = stop(gs, timeout=40)
        assert status == 0, gso.text()[-4000:]
        assert "PASSED" in gso.text()
    finally:
        stop(gs, timeout=0.1)
        if mp.poll() is None:
            with_stdin = mp.stdin
            if with_stdin is not None:
                try:
                    with_stdin.write("exit\n")
                    with_stdin.flush()
                except OSError:
                    pass
            stop(mp, timeout=5)
