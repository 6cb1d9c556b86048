"""`firmware-emu sim` end to end in a real subprocess; its MCAP, CSV and PNG read back."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from groundstation.mcaplog.schemas.registry import SCHEMAS

pytestmark = pytest.mark.slow  # `firmware-emu sim` in subprocesses (~4 s each)

BIN = Path(sys.executable).parent


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(BIN / "firmware-emu"), *args], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def _check_mcap(path: Path) -> dict[str, int]:
    with path.open("rb") as f:
        reader = make_reader(f)
        summ = reader.get_summary()
        assert summ is not None and summ.statistics is not None
        for ch in summ.channels.values():
            assert ch.schema_id != 0, f"channel {ch.topic} has no schema"
            schema = summ.schemas[ch.schema_id]
            assert schema.encoding == "jsonschema" and schema.name in SCHEMAS
        counts = {
            summ.channels[c].topic: n for c, n in summ.statistics.channel_message_counts.items()
        }
        n = 0
        for _schema, _channel, message in reader.iter_messages():
            assert isinstance(json.loads(message.data), dict)  # every message is JSON
            n += 1
        assert n == summ.statistics.message_count
    return counts


def test_validation_scenario_writes_csv_mcap_png(tmp_path: Path) -> None:
    out = tmp_path / "luuk.mcap"
    r = _run("sim", "luukkonen2011", "--out", str(out), "--csv", str(tmp_path / "v.csv"),
             "--quiet", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    assert "PASS" in r.stdout
    rows = list(csv.DictReader((tmp_path / "v.csv").open()))
    assert list(rows[0]) == ["t_s", "vehicle", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad",
                             "yaw_rad"]  # fmt: skip
    assert len(rows) == 2001 and float(rows[-1]["t_s"]) == pytest.approx(2.0)
    # the roll manoeuvre leaves φ ≈ 0.42 rad (double integral of the torque pulse)
    assert float(rows[-1]["roll_rad"]) == pytest.approx(0.428, abs=0.01)
    counts = _check_mcap(out)
    assert counts["/quad1/truth/state"] == 2001
    assert (tmp_path / "luuk.png").stat().st_size > 10_000


def test_closed_loop_sim_defaults_into_logs_and_reads_back(tmp_path: Path) -> None:
    r = _run("sim", "hover", "--seed", "3", "--duration", "6", "--calibration-s", "1", "--quiet",
             cwd=tmp_path)  # fmt: skip
    assert r.returncode in (0, 1), r.stderr  # 6 s is too short for the hover criteria
    base = tmp_path / "logs" / "hover-seed3"
    counts = _check_mcap(base.with_suffix(".mcap"))
    for stream in ("truth/pose", "truth/state", "imu", "motors", "hl_command", "setpoint",
                   "autopilot", "mocap/pose"):  # fmt: skip
        assert counts[f"/quad1/{stream}"] > 0, stream
    assert counts["/events"] >= 3 and counts["/scenario/result"] == 1
    # 100 Hz truth over boot (≈ 2.5 s) + 6 s of flight
    assert 700 < counts["/quad1/truth/state"] < 1000
    rows = list(csv.DictReader(base.with_suffix(".csv").open()))
    z = [float(row["z_m"]) for row in rows]
    assert max(z) > 0.5 and all(math.isfinite(v) for v in z)
    assert base.with_suffix(".png").stat().st_size > 10_000
    cmd = [str(BIN / "groundstation"), "log", "info", str(base.with_suffix(".mcap"))]
    info = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert info.returncode == 0 and "complete:  yes" in info.stdout
    assert "/quad1/truth/pose" in info.stdout and "foxglove.PoseInFrame" in info.stdout
