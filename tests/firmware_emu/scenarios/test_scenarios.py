"""The foundation's scenarios pass their criteria over many seeds, with IMU bias and noise on."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from firmware_emu.physics.imu import ImuParams
from firmware_emu.scenarios import get_scenario
from firmware_emu.sim.runner import SimConfig, run_scenario

SEEDS = range(20)


@pytest.mark.slow  # 80 flights (4 scenarios x 20 seeds), ~1-3 s each
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", ["hover", "point-to-point", "push", "two-vehicles"])
def test_scenario_passes_with_bias_and_noise(name: str, seed: int) -> None:
    spec = get_scenario(name)
    assert spec.imu.bias_enabled and spec.imu.noise_enabled  # the defaults are the real IMU
    run = run_scenario(spec, SimConfig(seed=seed))
    assert run.result.passed, run.result.report()


@pytest.mark.slow  # two long flights, ~12 s
def test_broadcast_latency_is_measurably_worse_than_hover() -> None:
    worse = 0
    for seed in range(5):
        hover = run_scenario(get_scenario("hover"), SimConfig(seed=seed)).result
        bcast = run_scenario(get_scenario("broadcast-latency"), SimConfig(seed=seed)).result
        assert hover.passed
        if bcast.metrics["quad1.rms_error_m"] > 10 * hover.metrics["quad1.rms_error_m"]:
            worse += 1
    assert worse == 5


def test_same_seed_same_flight_other_seed_other_flight() -> None:
    spec = dataclasses.replace(get_scenario("hover"), calibration_s=2.0, flight_s=4.0)
    a = run_scenario(spec, SimConfig(seed=7)).recording.vehicles["quad1"].arrays()["state"]
    b = run_scenario(spec, SimConfig(seed=7)).recording.vehicles["quad1"].arrays()["state"]
    c = run_scenario(spec, SimConfig(seed=8)).recording.vehicles["quad1"].arrays()["state"]
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_no_flight_without_calibration_finishing() -> None:
    """The runner arms only when the autopilot reports calibration done (40 s by default)."""
    run = run_scenario(get_scenario("hover"), SimConfig(seed=0, flight_s=1.0))
    t_start = run.result.metrics["flight_start_s"]
    assert t_start > 40.0
    arm_events = [t for t, e in run.recording.events if "ARM accepted" in e]
    assert len(arm_events) == 1 and arm_events[0] > 40.0


def test_ideal_imu_flies_the_same_scenarios() -> None:
    spec = dataclasses.replace(get_scenario("point-to-point"), imu=ImuParams.ideal())
    assert run_scenario(spec, SimConfig(seed=0)).result.passed


@pytest.mark.slow  # a long flight, ~8 s
def test_thesis_v1_wire_flies_but_its_whole_degrees_cost_precision() -> None:
    """Point to point over the thesis's packet (whole degrees) and over v2 (0.01°)."""
    from firmware_emu.link.setup import LinkSetup

    steady = {}
    for proto in ("v1", "v2"):
        spec = dataclasses.replace(
            get_scenario("point-to-point"), link=LinkSetup(proto, "node-to-node")
        )
        errs = []
        for seed in range(3):
            r = run_scenario(spec, SimConfig(seed=seed)).result
            assert r.passed, r.report()
            errs.append(r.metrics["quad1.max_steady_error_m"])
        steady[proto] = float(np.mean(errs))
    assert steady["v1"] > 1.5 * steady["v2"]
