"""A SIGKILL of every process mid-flight costs at most 0.25 s of each log (issue 15).

`groundstation --headless … --emulate` in real time: the ground station's process, its runtime
(a child in its own session) and `firmware-emu serve` (the emulator), all killed with SIGKILL
at one instant while two vehicles fly. Each log is then recovered (`log recover`'s code), and
what it lost is the kill's instant on the log's own clock (its `clock` record: t = 0 on
CLOCK_MONOTONIC) less its last recovered message. The real-time shells end a chunk every
`REALTIME_FLUSH_INTERVAL_S` (0.15 s) after a tick, so that is at most 0.15 s, a tick and serve's
deferral of a flush into a tick's slack (0.05 s).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from groundstation.mcaplog.clock import read_clock
from groundstation.mcaplog.recover import recover
from tests.support.paths import ROOT
from tests.support.processes import Output

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

MAX_LOSS_S = 0.25

FLIGHT = """\
wait ready * timeout=40
arm *
wait armed * timeout=5
goto quad1 0.3 0.0 0.8
goto quad2 -0.3 0.0 0.8
wait reached * tol=0.25 timeout=25
sleep 60
"""


@pytest.mark.timeout(180)
def test_sigkill_of_every_process_costs_at_most_a_quarter_second_of_each_log(
    tmp_path: Path,
) -> None:
    script = tmp_path / "fly.flight"
    script.write_text(FLIGHT)
    gs_log = tmp_path / "gs.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "groundstation", "--headless", str(script), "--emulate",
         "--vehicles", "2", "--calibration-s", "1", "--log", str(gs_log)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )  # fmt: skip
    out = Output(proc)
    try:
        out.expect(r"^ok .*line 6: wait reached", timeout=90)  # both flying at their set points
        time.sleep(1.0)  # flying on, every log writing
        procs = [psutil.Process(proc.pid), *psutil.Process(proc.pid).children(recursive=True)]
        names = [" ".join(p.cmdline()[1:4]) for p in procs]
        assert any("firmware_emu" in n or "firmware-emu" in n for n in names), names
        assert len(procs) >= 3, names  # the ground station, its runtime, the emulator
        t_kill = time.monotonic()
        for p in procs:
            os.kill(p.pid, signal.SIGKILL)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=20)
    psutil.wait_procs(procs, timeout=20)
    logs = sorted(tmp_path.glob("*.mcap"))
    assert {p.name for p in logs} >= {"gs.mcap", "gs-emu.mcap"}, logs
    lost = {}
    for log in logs:
        origin = read_clock(log)
        assert origin is not None, f"{log.name} has no clock record"
        rep = recover(log, tmp_path / "recovered" / log.name)
        assert not rep.was_complete and rep.last_ns is not None, (log.name, out.text()[-3000:])
        t_kill_log = t_kill - origin.monotonic_ns / 1e9  # the kill on this log's clock
        lost[log.name] = t_kill_log - rep.last_ns / 1e9
    print("lost at the kill [s]:", {k: round(v, 3) for k, v in lost.items()})
    for name, s in lost.items():
        assert -0.05 <= s <= MAX_LOSS_S, (name, lost)
