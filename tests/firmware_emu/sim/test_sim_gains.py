"""`firmware-emu sim --kp/--kd/--hl-rate/--fw` and `firmware-emu compare` on real lockstep runs.

The runs are point-to-point (thesis fig 4.8) cut to its first leg (x: 0 → 1 m at flight time
8 s), seeded, with the thesis's 40 s calibration so that the IMU bias is calibrated out and the
step response is the controller's, not the bias's.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest

from firmware_emu.cli.main import main
from firmware_emu.cli.sim import read_run
from firmware_emu.scenarios import get_scenario
from firmware_emu.sim.compare import (
    RunRecord,
    compare_rows,
    compare_table,
    run_from_log,
    select_rows,
    versus,
)
from firmware_emu.sim.errors import CompareError, SimSetupError
from firmware_emu.sim.overrides import with_gains, with_hl_rate
from firmware_emu.sim.runner import SimConfig, run_scenario
from groundstation.mcaplog.reader import read_messages
from groundstation.mcaplog.topics import VehicleTopics
from groundstation.mcaplog.writer import LogWriter

P2P = ["sim", "point-to-point", "--seed", "1", "--duration", "14", "--quiet"]
RISE = "quad1.leg1.x.rise_s"
OVERSHOOT = "quad1.leg1.x.overshoot_pct"


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("runs")
    logs = {
        "base": d / "base.mcap",
        "kp1": d / "kp1.mcap",
        "fw": d / "fw.mcap",
    }
    extra = {"base": [], "kp1": ["--kp", "1"], "fw": ["--fw", "rate_p_us=9,9,70"]}
    for key, path in logs.items():
        # 14 s is too short for the later legs' criteria: exit 1 (FAIL) is expected
        assert main([*P2P, *extra[key], "--out", str(path)]) in (0, 1)
    return logs


def _metrics(path: Path) -> dict[str, float]:
    return dict(read_run(path).result["metrics"])


@pytest.mark.slow  # the `runs` fixture flies three scenarios (~5 s)
def test_softer_kp_rises_slower_and_overshoots_less(runs: dict[str, Path]) -> None:
    """Halving kp with kd kept: ωn = √kp drops, ζ = kd / (2√kp) rises (0.60 → 0.85)."""
    base, soft = _metrics(runs["base"]), _metrics(runs["kp1"])
    assert soft[RISE] > 1.4 * base[RISE]  # ≥ √2 slower from ωn alone, more from ζ
    assert soft[OVERSHOOT] < base[OVERSHOOT]
    meta_base, meta_soft = read_run(runs["base"]).metadata, read_run(runs["kp1"]).metadata
    assert meta_base["kp"] == "2,2,2" and meta_base["overrides"] == "none"
    assert meta_soft["kp"] == "1,1,1" and meta_soft["kd"] == "1.7,1.7,2.4"
    assert meta_soft["overrides"] == "kp1" and meta_soft["hl_rate_hz"] == "20"


@pytest.mark.slow  # the `runs` fixture
def test_fw_override_reaches_the_firmware_twin_and_the_log(runs: dict[str, Path]) -> None:
    def rate_p(path: Path) -> list[float]:
        topic = VehicleTopics.of("quad1").fw_config
        (msg,) = list(read_messages(path, [topic]))
        return list(msg.data["autopilot"]["rate_p_us"])

    assert rate_p(runs["fw"]) == [9.0, 9.0, 70.0]
    assert rate_p(runs["base"])[0] > 15.0  # the tuned default (~19.6 µs/(rad/s))
    meta = read_run(runs["fw"]).metadata
    assert '"rate_p_us": [9, 9, 70]' in meta["fw_overrides"]
    assert re.fullmatch(r"fw[0-9a-f]{6}", meta["overrides"])
    # half the rate P (the attitude loop's damping): the attitude overshoots its set point,
    # so the flight's peak tilt grows (measured 10.8° → 14.0°; 12 µs gives 12.7°, 30 µs 9.6°)
    tilt = "quad1.peak_tilt_deg"
    assert _metrics(runs["fw"])[tilt] > 1.1 * _metrics(runs["base"])[tilt]


@pytest.mark.slow  # the `runs` fixture
def test_compare_prints_both_runs_the_baseline_and_the_ratio(
    runs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    capsys.readouterr()
    assert main(["compare", str(runs["base"]), str(runs["kp1"])]) == 0
    out = capsys.readouterr().out
    assert f"A (baseline) = {runs['base']}" in out and f"B = {runs['kp1']}" in out
    assert "B vs A" in out and "×r = run / baseline" in out
    (row,) = [line for line in out.splitlines() if line.startswith(RISE + " ")]
    a, b, ratio = row.split()[1:]
    assert ratio == f"×{float(b) / float(a):.3g}"
    assert float(b) > float(a)
    (kp,) = [line.split()[1:] for line in out.splitlines() if line.startswith("kp ")]
    assert kp == ["2,2,2", "1,1,1"]
    verdicts = [line for line in out.splitlines() if line.startswith("quad1.max_overshoot_pct")]
    assert "PASS" in verdicts[0] or "FAIL" in verdicts[0]
    # filtered: only leg 1 rows that differ (plus the run's metadata)
    assert main(["compare", str(runs["base"]), str(runs["kp1"]), "--match", "*leg1*",
                 "--changed"]) == 0  # fmt: skip
    lines = capsys.readouterr().out.splitlines()
    assert any(line.startswith(RISE) for line in lines)
    assert not any(line.startswith("quad1.leg2") for line in lines)


@pytest.mark.slow  # the `runs` fixture
def test_compare_refuses_a_log_without_a_result(
    runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "gs.mcap"  # a real MCAP as a serve or ground-station run writes it
    with LogWriter(other, metadata={"program": "groundstation"}) as w:
        w.event(0, "hello")
    assert main(["compare", str(runs["base"]), str(other)]) == 2
    err = capsys.readouterr().err
    assert "no scenario result record" in err and str(other) in err
    assert main(["compare", str(runs["base"]), str(tmp_path / "missing.mcap")]) == 2
    assert main(["compare", str(runs["base"])]) == 2  # nothing to compare against


def test_an_override_without_out_gets_its_own_file_names(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    args = ["sim", "hover", "--calibration-s", "1", "--duration", "1", "--quiet"]
    assert main([*args, "--kp", "1.5", "--kd", "1.7,1.7,2", "--hl-rate", "10"]) in (0, 1)
    out = capsys.readouterr().out
    stem = "hover-seed0-kp1.5-kd1.7_1.7_2-hl10"
    logs = tmp_path / "logs"
    assert (logs / f"{stem}.mcap").is_file() and (logs / f"{stem}.csv").is_file()
    assert "log:    logs/hover-seed0-kp1.5-kd1.7_1.7_2-hl10.mcap" in out
    assert "kp = 1.5, kd = 1.7,1.7,2" in out and "HL loop: 10 Hz [--hl-rate]" in out
    assert read_run(logs / f"{stem}.mcap").metadata["hl_rate_hz"] == "10"
    assert not (tmp_path / "logs" / "hover-seed0.mcap").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--fw", "rate_q_us=1"], "valid fields: angle_p"),
        (["--fw", "rate_hz=400"], "cannot be changed in a run"),
        (["--fw", "rate_p_us=5"], "rate_p_us needs 3 values"),
        (["--kp", "nan"], "finite and > 0"),
        (["--kp", "inf,1,1"], "finite and > 0"),
        (["--kp", "0"], "finite and > 0"),
        (["--kd", "-1"], "finite and >= 0"),
        (["--hl-rate", "500"], "10–100 Hz"),
        (["--hl-rate", "15"], "whole rates: 10, 20, 25, 40, 50, 100"),
    ],
)
def test_bad_gains_and_parameters_are_refused_before_anything_runs(
    args: list[str],
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["sim", "hover", "--quiet", *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "logs").exists()


def test_coupling_scenario_says_its_schedules_are_not_changed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sc.mcap"
    assert main(["sim", "static-coupling", "--duration", "0.5", "--kp", "1.5", "--quiet",
                 "--out", str(out)]) in (0, 1)  # fmt: skip
    text = capsys.readouterr().out
    assert "flies its gain schedules" in text and "joint_schedule" in text
    assert read_run(out).metadata["gain_schedule"] == "yes"


def test_hl_rate_changes_how_often_the_ground_station_ticks() -> None:
    spec = dataclasses.replace(get_scenario("hover"), calibration_s=1.0)
    n20 = len(run_scenario(spec, SimConfig(seed=2, flight_s=2.0)).recording.vehicles["quad1"].hl_t)
    spec10 = with_hl_rate(spec, 10.0)
    rec10 = run_scenario(spec10, SimConfig(seed=2, flight_s=2.0)).recording.vehicles["quad1"]
    assert spec10.hl_rate_hz == 10.0
    assert len(rec10.hl_t) == pytest.approx(n20 / 2, abs=2)


def test_with_gains_reaches_every_vehicle_and_refuses_bad_gains() -> None:
    from groundstation.control.pd import PDGains

    spec = get_scenario("two-vehicles")
    own = dataclasses.replace(spec.vehicles[1], gains=PDGains.uniform(3.0, 2.0))
    spec = dataclasses.replace(spec, vehicles=(spec.vehicles[0], own))
    tuned = with_gains(spec, kp=(1.0, 1.0, 1.0))
    assert tuned.gains.kp == (1.0, 1.0, 1.0) and tuned.gains.kd == spec.gains.kd
    g1 = tuned.vehicles[1].gains
    assert g1 is not None and g1.kp == (1.0, 1.0, 1.0) and g1.kd == (2.0, 2.0, 2.0)
    assert tuned.vehicles[0].gains is None
    assert with_gains(spec, kd=(0.0, 0.0, 0.0)).gains.kd == (0.0, 0.0, 0.0)  # kd = 0 is allowed
    for bad in [(math.nan, 1.0, 1.0), (-1.0, 1.0, 1.0), (1.0, 1.0)]:
        with pytest.raises(SimSetupError):
            with_gains(spec, kp=bad)


# -- the pure table ---------------------------------------------------------------------------
def _rec(path: str, kp: str, value: float | None, ok: bool, extra: float) -> RunRecord:
    crit = [{"name": "err_m", "value": value, "limit": 0.1, "op": "<=", "ok": ok}]
    result = {"name": "hover", "passed": ok, "criteria": crit,
              "metrics": {"err_m": value, "zero": extra, "same": 1.0}}  # fmt: skip
    return run_from_log(path, {"scenario": "hover", "seed": "0", "kp": kp}, [result])


def test_compare_rows_ratio_difference_same_and_missing() -> None:
    a = _rec("a.mcap", "2,2,2", 0.05, True, 0.0)
    b = _rec("b.mcap", "1,1,1", 0.2, False, 0.5)
    c = _rec("c.mcap", "1,1,1", None, False, 0.0)  # a non-finite value is logged as null
    rows = {r.name: r for r in compare_rows([a, b, c])}
    assert rows["kp"].cells == ("2,2,2", "1,1,1", "1,1,1")
    assert rows["fw_overrides"].cells == ("?", "?", "?")  # not in these records
    assert rows["result"].cells == ("PASS", "FAIL", "FAIL")
    err = rows["err_m"]
    assert err.kind == "criterion" and err.limit == "<= 0.1"
    assert err.cells == ("0.05 PASS", "0.2 FAIL", "n/a FAIL")
    assert err.vs[0].kind == "ratio" and err.vs[0].value == pytest.approx(4.0)
    assert err.vs[1].kind == "none"
    assert rows["zero"].vs[0].kind == "diff" and rows["zero"].vs[0].value == 0.5
    assert rows["zero"].vs[1].kind == "same" and rows["same"].vs[0].text() == "="
    assert [r.name for r in select_rows(list(rows.values()), changed_only=True)
            if r.kind != "info"] == ["err_m", "zero"]  # fmt: skip
    assert versus(2.0, 3.0).text() == "×1.5" and versus(0.0, -1.0).text() == "Δ-1"
    table = compare_table([a, b])
    assert "A (baseline) = a.mcap" in table and "×4" in table


def test_run_from_log_refuses_no_or_many_results() -> None:
    with pytest.raises(CompareError, match="no scenario result record"):
        run_from_log("serve.mcap", {}, [])
    with pytest.raises(CompareError, match="2 scenario result records"):
        run_from_log("x.mcap", {}, [{"passed": True, "metrics": {}}] * 2)


def test_a_step_that_never_settled_is_logged_as_inf_and_compared_as_such(
    tmp_path: Path,
) -> None:
    """JSON has no inf: the log used to write null, so "never settled" could not be told from
    "missing". Through a real SimLog and back."""
    from firmware_emu.scenarios.base import ScenarioResult
    from firmware_emu.scenarios.metrics import Criterion
    from firmware_emu.sim.log import SimLog

    paths = []
    for name, settle in (("a", 3.0), ("b", math.inf), ("c", math.inf)):
        path = tmp_path / f"{name}.mcap"
        log = SimLog(path, metadata={"scenario": "hover", "seed": "0"})
        crit = (Criterion("settling_s", settle, 6.0),)
        log.result(1.0, ScenarioResult("hover", 0, settle < 6.0, crit, {"rise_s": math.nan}))
        log.close()
        paths.append(path)
    runs = [read_run(p) for p in paths]
    assert runs[1].result["criteria"][0]["value"] == "inf"
    rows = {r.name: r for r in compare_rows(runs)}
    settling = rows["settling_s"]
    assert settling.cells == ("3 PASS", "inf FAIL", "inf FAIL")
    assert settling.vs[0].kind == "none"  # a number against inf: not a ratio
    assert rows["rise_s"].cells == ("nan", "nan", "nan")
