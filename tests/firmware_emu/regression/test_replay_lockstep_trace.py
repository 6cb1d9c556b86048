"""Lockstep logs (`firmware-emu sim --out`) carry the firmware trace: `firmware-emu replay` on
them is bit-exact, and a changed gain diverges at a reported tick."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from firmware_emu.cli.main import main as emu_main
from firmware_emu.regression.errors import ReplayError
from firmware_emu.regression.rerun import parse_overrides, replay_log
from firmware_emu.scenarios import get_scenario
from firmware_emu.sim.log import SimLog
from firmware_emu.sim.runner import SimConfig, run_scenario
from groundstation.mcaplog.reader import read_messages

FLIGHT_S = 2.0
CALIBRATION_S = 0.5


def _hover_log(path: Path, fw_trace: bool = True) -> int:
    """A short hover in lockstep, logged; returns its number of 200 Hz ticks."""
    spec = dataclasses.replace(get_scenario("hover"), calibration_s=CALIBRATION_S)
    log = SimLog(path, fw_trace=fw_trace)
    try:
        run = run_scenario(spec, SimConfig(seed=1, flight_s=FLIGHT_S), log=log)
    finally:
        log.close()
    assert run.result.metrics.get("flight_start_s", 0.0) > 0.0  # it armed and flew
    return round(run.sim_seconds / 0.005)


@pytest.fixture(scope="module")
def hover_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    path = tmp_path_factory.mktemp("lockstep") / "hover.mcap"
    return path, _hover_log(path)


def test_lockstep_log_replays_bit_exact(hover_log: tuple[Path, int]) -> None:
    path, ticks = hover_log
    (config,) = [m.data for m in read_messages(path, ["/quad1/fw/config"])]
    assert config["vehicle"] == "quad1" and config["firmware"]["protocol"] == "v2"
    trace = [m.data for m in read_messages(path, ["/quad1/fw/trace"])]
    assert len(trace) == ticks  # one record per tick, none lost
    assert any(r["rx"] for r in trace) and any(r["reply"] for r in trace)  # the link's bytes
    assert max(max(r["pulses_us"]) for r in trace) > 1300.0  # it flew: the test has teeth
    (res,) = replay_log(path)
    assert res.ok and res.ticks == ticks


def test_lockstep_log_with_a_changed_rate_gain_diverges(hover_log: tuple[Path, int]) -> None:
    path, ticks = hover_log
    (config,) = [m.data for m in read_messages(path, ["/quad1/fw/config"])]
    kp = config["autopilot"]["rate_p_us"]
    changed = ",".join(str(1.25 * g) for g in kp)
    (bad,) = replay_log(path, overrides=parse_overrides([f"rate_p_us={changed}"]))
    d = bad.divergence
    assert d is not None and d.output == "pulses_us"
    trace = [m.data for m in read_messages(path, ["/quad1/fw/trace"])]
    first_armed = next(i for i, r in enumerate(trace, start=1) if max(r["pulses_us"]) > 1000.0)
    assert first_armed <= d.tick < ticks  # not before it armed; reported at a tick of the run
    assert d.recorded == trace[d.tick - 1]["pulses_us"] and d.replayed != d.recorded
    assert d.t == trace[d.tick - 1]["t"]


def test_cli_replays_a_lockstep_sim_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "hover.mcap"
    argv = ["sim", "hover", "--calibration-s", str(CALIBRATION_S), "--duration", "1.5",
            "--out", str(out), "--quiet"]  # fmt: skip
    emu_main(argv)  # the hover's pass/fail does not matter here, only its log
    capsys.readouterr()
    assert emu_main(["replay", str(out)]) == 0
    assert "bit-exact" in capsys.readouterr().out
    assert emu_main(["replay", str(out), "--override", "rate_p_us=(30.0, 30.0, 90.0)"]) == 1
    assert "first divergence at tick" in capsys.readouterr().out


def test_fw_trace_off_leaves_the_log_unreplayable(tmp_path: Path) -> None:
    path = tmp_path / "plain.mcap"
    _hover_log(path, fw_trace=False)
    topics = {m.topic for m in read_messages(path)}
    assert "/quad1/truth/state" in topics
    assert not any("/fw/" in t for t in topics)
    with pytest.raises(ReplayError):
        replay_log(path)
