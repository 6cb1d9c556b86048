"""`groundstation plot`: figures of each kind from real MCAP files, runs overlaid, events marked."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from groundstation.cli.main import main
from groundstation.figures.data import KINDS, figure_panels, run_data
from groundstation.mcaplog.payloads import pose_in_frame
from groundstation.mcaplog.reader import read_messages
from groundstation.mcaplog.writer import LogWriter


def _log(path: Path, gain: float, *, close: bool = True) -> None:
    w = LogWriter(path)
    for k in range(200):  # 2 s at 100 Hz
        t = k / 100
        tn = round(t * 1e9)
        z = 1.0 - math.exp(-gain * t)
        w.write("/quad1/mocap/pose", tn, pose_in_frame(tn, (0.0, 0.0, z), 0.0, 0.0, 0.0))
        w.write("/quad1/imu", tn, {"t": t, "roll": 0.1 * z, "pitch": 0.0, "yaw": 0.0,
                                   "p": 0.0, "q": 0.0, "r": 0.0})  # fmt: skip
        w.write("/quad1/motors", tn, {"t": t, "pulses_us": [1500.0 + k, 1500.0, 1500.0, 1500.0]})
        if k % 5 == 0:
            sp = {"roll": 0.1, "pitch": 0.0, "yaw": 0.0, "thrust_us": 1550.0, "yaw_mocap": 0.0}
            w.write("/quad1/setpoint", tn, {**sp, "seq": k})
            xyz = {"x": 0.0, "y": 0.0, "z": 1.0}
            w.write("/quad1/station", tn, {"t": t, "mode": "goto", "position_estimate": xyz,
                                           "velocity_estimate": xyz, "position_setpoint": xyz,
                                           "sent": True})  # fmt: skip
        if k % 50 == 0:
            w.write("/quad1/link", tn, {"bytes_rx": 10 * k, "bytes_tx": 30 * k, "frames_ok": k,
                                        "frames_bad": 0, "uplink_latency_mean_s": 0.01,
                                        "uplink_lost_bytes": 0})  # fmt: skip
    w.event(round(0.5e9), "quad1: mode goto")
    if close:
        w.close()
    else:
        w.flush()  # a crashed writer: complete chunks, no footer


def test_panels_hold_the_logged_values(tmp_path: Path) -> None:
    _log(tmp_path / "a.mcap", 2.0)
    run = run_data("a", read_messages(tmp_path / "a.mcap"))
    z = figure_panels("position", [run])[2]
    measured = next(ln for ln in z.lines if not ln.dashed)
    assert measured.y[100] == pytest.approx(1.0 - math.exp(-2.0))
    assert any(ln.dashed and np.all(ln.y == 1.0) for ln in z.lines)
    roll = figure_panels("attitude", [run])[0]
    assert next(ln for ln in roll.lines if ln.dashed).y[0] == pytest.approx(math.degrees(0.1))
    m1 = figure_panels("motors", [run])[0].lines[0]
    assert m1.y[10] == 1510.0
    rate = figure_panels("link", [run])[0].lines[0]
    assert rate.y[0] == pytest.approx(10 * 50 / 0.5)
    assert run.events == [(0.5, "quad1: mode goto")]


@pytest.mark.slow  # renders every kind of figure
def test_cli_every_kind_overlays_two_runs_and_recovers_a_broken_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _log(tmp_path / "a.mcap", 2.0)
    _log(tmp_path / "b.mcap", 4.0, close=False)
    for kind in KINDS:
        out = tmp_path / f"{kind}.png"
        rc = main(["plot", str(tmp_path / "a.mcap"), str(tmp_path / "b.mcap"), "--out",
                   str(out), "--kind", kind])  # fmt: skip
        assert rc == 0 and out.stat().st_size > 10_000, kind
    err = capsys.readouterr().err
    assert "b.mcap is incomplete" in err and "recovered" in err
    runs = [run_data(n, read_messages(tmp_path / f"{n}.mcap")) for n in "ab"]
    z = figure_panels("position", runs)[2]
    assert {ln.label for ln in z.lines} >= {"a: quad1 mocap", "b: quad1 mocap"}
