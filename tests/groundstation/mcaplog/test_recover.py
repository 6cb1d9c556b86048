"""Crash recovery: a logging process killed with SIGKILL loses at most ~1 s of messages."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from mcap.reader import make_reader

from groundstation.cli.main import main
from groundstation.mcaplog.reader import read_messages, summary
from groundstation.mcaplog.recover import is_complete, recover, usable_log
from tests.support.paths import ROOT

pytestmark = pytest.mark.slow  # logging subprocesses in real time, killed

# A logging process: writes a message every 2 ms of wall clock (500 Hz) with log time = wall
# time since start, reports on stdout how far it got, stops cleanly on SIGTERM.
_LOGGER = textwrap.dedent(
    """
    import signal, sys, time
    from groundstation.mcaplog import LogWriter
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    w = LogWriter(sys.argv[1])
    t0 = time.monotonic()
    n = 0
    while not stop:
        t = time.monotonic() - t0
        n += 1
        w.write("/quad1/imu", int(t * 1e9), {"t": t, "roll": 0.0, "pitch": 0.0, "yaw": 0.0,
                                             "p": 0.0, "q": 0.0, "r": float(n)})
        if n % 50 == 0:
            print(n, t, flush=True)
        time.sleep(0.002)
    w.close()
    print("closed", n, flush=True)
    """
)


def _start(path: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-c", _LOGGER, str(path)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )


def _run_until(proc: subprocess.Popen[str], t_min: float) -> tuple[int, float]:
    """Read progress lines until the child's own clock passes t_min; (count, log time)."""
    assert proc.stdout is not None
    while True:
        line = proc.stdout.readline()
        assert line, "logger died early"
        n, t = line.split()
        if float(t) >= t_min:
            return int(n), float(t)


def test_sigkill_loses_at_most_about_one_second(tmp_path: Path) -> None:
    log = tmp_path / "killed.mcap"
    proc = _start(log)
    n_written, t_written = _run_until(proc, 3.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not is_complete(log)
    # the mcap library's indexed reader gets nothing from the file
    with open(log, "rb") as f:
        try:
            indexed = sum(1 for _ in make_reader(f).iter_messages())
        except Exception:
            indexed = 0
    assert indexed == 0
    report = recover(log, tmp_path / "fixed.mcap")
    assert not report.was_complete and report.messages > 0
    assert is_complete(report.output)
    got = [m.data["r"] for m in read_messages(report.output)]
    assert got == [float(i) for i in range(1, len(got) + 1)]  # a prefix, nothing out of order
    assert report.last_ns is not None
    lost_s = t_written - report.last_ns / 1e9
    # the writer ends a chunk every ~1 s of wall clock; everything before the last one survives
    assert lost_s <= 1.3, (lost_s, n_written, report.messages)
    assert n_written - report.messages <= 1.3 * 500
    # and the recovered file is indexed: the seeking reader finds all of it
    with open(report.output, "rb") as f:
        r = make_reader(f)
        assert r.get_summary() is not None
        assert sum(1 for _ in r.iter_messages()) == report.messages


def test_clean_stop_loses_nothing(tmp_path: Path) -> None:
    log = tmp_path / "clean.mcap"
    proc = _start(log)
    _run_until(proc, 1.5)
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=20)
    n_total = int(out.strip().splitlines()[-1].split()[1])
    assert is_complete(log)
    assert summary(log).message_count == n_total
    path, report = usable_log(log)
    assert path == log and report is None
    rep = recover(log, tmp_path / "copy.mcap")
    assert rep.was_complete and rep.messages == n_total


def test_cli_recover_and_info_on_the_fly(tmp_path: Path, capsys: object) -> None:
    log = tmp_path / "killed.mcap"
    proc = _start(log)
    _run_until(proc, 1.6)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert main(["log", "info", str(log)]) == 0
    out = capsys.readouterr()  # type: ignore[attr-defined]
    assert "incomplete" in out.out and "recovered" in out.err
    assert "/quad1/imu" in out.out
    fixed = tmp_path / "fixed.mcap"
    assert main(["log", "recover", str(log), "-o", str(fixed)]) == 0
    out = capsys.readouterr()  # type: ignore[attr-defined]
    assert "recovered:" in out.out and is_complete(fixed)
