"""A run's parameters reach the scenario it flies (what coupling_sweep.py built by hand)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from firmware_emu.sim.errors import SimSetupError
from firmware_emu.sweep.plan import make_task
from firmware_emu.sweep.run import execute
from firmware_emu.sweep.variant import FIXED_SCHEDULES, build_run
from groundstation.scenarios.catalogue import DOCK, INTERCEPT_SCHEDULE


def test_target_speed_schedule_and_coupling_knobs() -> None:
    spec, cfg = build_run(
        "intercept-maneuver",
        {
            "target_speed_m_s": 1.5,
            "schedule": "off-low",
            "lower_active": False,
            "trim": False,
            "yaw_offset_deg": 45.0,
            "duration_s": 9.0,
        },
        3,
    )
    assert spec.name == "intercept-maneuver"
    assert {w.velocity for w in spec.waypoints} >= {(1.5, 0, 0), (0.0, 1.5, 0.0)}
    cs = spec.coupling
    assert cs is not None
    assert cs.schedule is FIXED_SCHEDULES["off-low"]
    assert (cs.lower_active, cs.trim) == (False, None)
    assert cs.intercept.yaw_offset_rad == pytest.approx(math.pi / 4)
    assert (cfg.seed, cfg.flight_s) == (3, 9.0)


def test_components_stage_gains_link_and_fw() -> None:
    spec, cfg = build_run(
        "intercept",
        {
            "kp.z": 3.5,
            "intercept.dock.kp.xy": 5.0,
            "link.preset": "broadcast",
            "link.loss_prob": 0.2,
            "fw.rate_p_us": 12.0,
            "hl_rate_hz": 40.0,
        },
        0,
    )
    assert spec.gains.kp == (2.0, 2.0, 3.5)
    cs = spec.coupling
    assert cs is not None
    dock = cs.schedule.stages[INTERCEPT_SCHEDULE.index("dock")]
    assert dock.gains.kp == (5.0, 5.0, DOCK.kp[2]) and dock.gains.kd == DOCK.kd
    lp = spec.link.link_params()
    assert (spec.link.preset, lp.loss_prob, lp.base_latency_s) == ("broadcast", 0.2, 0.6)
    assert cfg.fw_overrides == {"rate_p_us": (12.0, 12.0, 12.0)}
    assert spec.hl_rate_hz == 40.0


def test_a_value_the_scenario_cannot_take_raises_in_the_run_and_becomes_an_error_row() -> None:
    with pytest.raises(SimSetupError, match="hl-rate"):
        build_run("hover", {"hl_rate_hz": 7.0}, 0)
    row = execute(make_task("hover", {"hl_rate_hz": 7.0}, 0))
    assert row["status"] == "error" and row["error"].startswith("SimSetupError: --hl-rate")
    assert "Traceback (most recent call last)" in row["traceback"]
    assert row["p.hl_rate_hz"] == 7.0 and row["seed"] == 0


def test_a_run_with_a_log_dir_writes_its_mcap_and_names_it_in_the_row(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    task = make_task("hover", {"calibration_s": 0.5, "duration_s": 0.5}, 1, log_dir=str(tmp_path))
    row = execute(task)
    assert row["status"] == "ok", row.get("traceback")
    log = tmp_path / f"hover-seed1-{task.key}.mcap"
    assert row["log"] == str(log)
    with log.open("rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert meta["quadlink"]["sweep_key"] == task.key
