"""Differential: the C firmware core (board comms + autopilot) against the twin
(firmware_emu.autopilot.comms.Firmware + Autopilot), in lockstep over randomised flights.

Each scenario (firmware/host/fwdiff.py) boots both, streams the ground station's encoded
frames through a UART-like byte trickle with bit errors and garbage, and runs the 200 Hz
loop with jittered ticks and an IMU stream that includes NaN/inf, clipped gyros and
unwrapped roll. Every tick: the ack bytes identical; telemetry and heartbeats identical in
every discrete field and within one count elsewhere; pulses, attitude, rates and integrators
within float32 tolerance; mode, failsafe stage, LED, counters and the last setpoint exact.
So calibration, arming and both failsafe stages change at the same ticks on both sides.
"""

from __future__ import annotations

import fwdiff
import pytest

SEEDS = range(40)


@pytest.mark.slow  # 40 lockstep flights
@pytest.mark.parametrize("seed", SEEDS)
def test_v2_firmware_matches_the_twin(seed: int) -> None:
    rep = fwdiff.run_firmware_scenario(fwdiff.Scenario(seed=seed, trig=seed % 2 == 1))
    assert rep.ticks == 1600 and rep.telemetry == 80 and rep.heartbeats == 8


@pytest.mark.slow  # 12 lockstep flights
def test_the_scenarios_cover_every_transition() -> None:
    transitions: list[tuple[int, str, str]] = []
    acks = armed = 0
    for seed in range(12):
        rep = fwdiff.run_firmware_scenario(fwdiff.Scenario(seed=seed))
        transitions += rep.transitions
        acks += rep.acks
        armed += rep.armed_ticks
    kinds = {(m, f) for _, m, f in transitions}
    assert {
        ("CALIBRATING", "NONE"),
        ("DISARMED", "NONE"),
        ("ARMED", "NONE"),
        ("ARMED", "LEVEL_DESCEND"),
        ("DISARMED", "MOTORS_OFF"),
    } <= kinds
    assert len(transitions) > 80 and acks > 60 and armed > 5000


@pytest.mark.slow  # 8 lockstep flights
@pytest.mark.parametrize("seed", range(8))
def test_v1_firmware_matches_the_twin(seed: int) -> None:
    # v1 carries set points only: commands go to both autopilots directly (out of band)
    rep = fwdiff.run_firmware_scenario(
        fwdiff.Scenario(seed=100 + seed, protocol="v1", direct_commands=True, trig=seed % 2 == 0)
    )
    assert rep.telemetry == 0 and rep.acks == 0
    assert rep.setpoints_accepted > 20


@pytest.mark.parametrize("corruption", [0.0, 0.02])
def test_firmware_matches_the_twin_on_clean_and_noisy_links(corruption: float) -> None:
    for seed in range(3):
        fwdiff.run_firmware_scenario(fwdiff.Scenario(seed=200 + seed, corruption=corruption))


@pytest.mark.slow  # a 40 s calibration
def test_firmware_matches_the_twin_through_the_real_40_s_calibration() -> None:
    sc = fwdiff.Scenario(seed=300, seconds=46.0, calibration_delay_s=40.0, calibration_window_s=1.0)
    rep = fwdiff.run_firmware_scenario(sc)
    assert rep.transitions[0][1] == "DISARMED"
    assert abs(rep.transitions[0][0] * fwdiff.STEP_US / 1e6 - 41.0) < 0.05


def test_a_shifted_failsafe_time_on_the_c_side_only_is_caught() -> None:
    """Deliberate disagreement (in the fixture, not the sources): the C autopilot gets a
    failsafe descend delay of 0.49 s instead of 0.5 s. The lockstep comparison must flag the
    transition that comes 10 ms early."""
    sc = fwdiff.Scenario(seed=1)
    fwdiff.run_firmware_scenario(sc)  # agrees as built
    with pytest.raises(fwdiff.MismatchError, match="level_descend"):
        fwdiff.run_firmware_scenario(sc, c_params_overrides={"failsafe_descend_after_s": 0.49})


def test_a_perturbed_gain_on_the_c_side_only_is_caught() -> None:
    with pytest.raises(fwdiff.MismatchError, match="pulses"):
        fwdiff.run_firmware_scenario(
            fwdiff.Scenario(seed=0), c_params_overrides={"rate_p_us": (19.8, 19.6, 105.1)}
        )
