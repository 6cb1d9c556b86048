"""The thesis's flights in lockstep, flown by ELFs under simavr against the firmware twin on
the same seed (one chip per vehicle): `point-to-point` (one ELF) and `two-vehicles` (two ELFs,
one thread each) by the flight ELF exactly as flashed (the thesis's 40 s calibration, twin
alike), `static-coupling` by two test ELFs (2 s calibration, `short_calibration(spec)` for the
twin: the IMU bias settling in proportion). Every run prints its criteria, twin and ELF side by
side, and the ELF's trajectory against the twin's (RMS and max position and attitude
difference); the criteria are the scenario's own (firmware_emu/scenarios/), never loosened.

Finding, fixed in firmware/core/estimator (test_firmware_estimator.py has the tests that fail
before the fix): the complementary filter pulled the tilt towards the accelerometer's -f/g in
flight, but a multirotor's accelerometer reads the thrust's specific force, along body z
whatever the tilt (firmware_emu/hil/imu.py models exactly that). During a leg the estimate
shrank towards level (telemetry attitude / truth = 0.80 at tilts over 3 deg) and the ELF failed
the step criteria the twin passes (overshoot 29-35 % vs 25 %, settling 7.7-7.9 s vs 6 s). Now
the estimator is gyro-only while armed, less gyro biases averaged over the still samples on the
ground. With the test ELF's 2 s on the ground those biases are 4.5x noisier than after the
thesis's 40 s (point-to-point seed 3: steady error 3.6 cm vs the 3 cm limit; 1.6 cm with the
flight ELF), so the step criteria are flown by the flight ELF.

What is left between ELF and twin (seed 3): 1.5-1.7 cm RMS, under 3 cm max of position and
0.15 deg RMS of roll/pitch. Timing: the ELF arms ~0.3 s later (setup()'s MPU delays, 10 Hz
telemetry), so the comparison is on flight time, and its loop samples the IMU at the MPU's
data-ready, not at the period's start. Estimator: the twin's IMU model hands the autopilot
truth + bias + noise; the ELF's filter integrates the gyros (0.2 deg/min of drift from the
residual bias), which is most of the steady-error difference (1.2-1.6 cm vs 0.15-0.28 cm).
Float rounding: the AVR's float32 against the twin's float64, below the others.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.support.hil import (
    criteria_table,
    difference,
    flight_elf,
    fly_twin_and_elf,
    short_cal_elf,
    short_calibration,
)

pytestmark = pytest.mark.slow

SEED = 3
FLIGHT_CAL_S = 40.0  # the flight ELF's calibration delay (the thesis's)
STEP_CRITERIA = ("max_overshoot_pct", "max_settling_s", "max_steady_error_m")


@pytest.fixture(scope="module")
def elf() -> Path:
    return short_cal_elf()


@pytest.fixture(scope="module")
def flight() -> Path:
    return flight_elf()


def _fly(name: str, elf: Path, *, as_flashed: bool = False) -> dict[str, Any]:
    """``as_flashed``: the flight ELF and the scenario's own 40 s calibration; else the test
    ELF and `short_calibration`."""
    from firmware_emu.scenarios import get_scenario

    spec = get_scenario(name)
    if as_flashed:
        twin, chip, wall_twin, wall_elf = fly_twin_and_elf(
            spec, elf, SEED, calibration_delay_s=FLIGHT_CAL_S
        )
    else:
        twin, chip, wall_twin, wall_elf = fly_twin_and_elf(short_calibration(spec), elf, SEED)
    table, elf_only = criteria_table(twin, chip)
    diffs = {v: difference(twin, chip, v) for v in chip.recording.vehicles}
    print(
        f"\n{name} seed {SEED}: wall twin {wall_twin:.1f} s, ELF {wall_elf:.1f} s for "
        f"{chip.sim_seconds:.1f} simulated s ({chip.sim_seconds / wall_elf:.2f}x real time)"
    )
    print(table)
    print(f"fail on the ELF, pass on the twin: {elf_only or 'none'}")
    for v, d in diffs.items():
        print(f"ELF vs twin, {v}: " + ", ".join(f"{k} {x:.4f}" for k, x in d.items()))
    return {"twin": twin, "chip": chip, "diffs": diffs, "elf_only": elf_only}


def _criterion(run: Any, name: str) -> Any:
    return next(c for c in run.result.criteria if c.name == name)


# -- point-to-point: one flight ELF ---------------------------------------------------------
@pytest.fixture(scope="module")
def p2p(flight: Path) -> Iterator[dict[str, Any]]:
    yield _fly("point-to-point", flight, as_flashed=True)


def test_point_to_point_twin_passes_and_the_elf_tracks_it(p2p: dict[str, Any]) -> None:
    assert p2p["twin"].result.passed, p2p["twin"].result.report()
    d = p2p["diffs"]["quad1"]
    # Measured (seed 3): position RMS 0.0145 m, max 0.026 m; roll/pitch RMS 0.15 deg, max
    # 0.78 deg; yaw max 0.22 deg (before the estimator's fix: 0.157 / 0.471 m, 2.53 / 6.31 deg).
    # Bounds ~2-3x.
    assert d["pos_rms_m"] < 0.04 and d["pos_max_m"] < 0.08
    assert d["att_rms_deg"] < 0.4 and d["att_max_deg"] < 2.0 and d["yaw_max_deg"] < 1.0


def test_point_to_point_elf_keeps_tilt_and_ground_criteria(p2p: dict[str, Any]) -> None:
    chip = p2p["chip"]
    for name in ("quad1.peak_tilt_deg", "quad1.ground_contact_steps"):
        assert _criterion(chip, name).ok, chip.result.report()


def test_point_to_point_elf_passes_the_step_criteria(p2p: dict[str, Any]) -> None:
    chip = p2p["chip"]
    failed = [f"quad1.{c}" for c in STEP_CRITERIA if not _criterion(chip, f"quad1.{c}").ok]
    assert not failed, chip.result.report()


# -- two-vehicles: two flight ELFs -----------------------------------------------------------
@pytest.fixture(scope="module")
def two(flight: Path) -> Iterator[dict[str, Any]]:
    yield _fly("two-vehicles", flight, as_flashed=True)


def test_two_vehicles_by_two_elfs_separation_tilt_ground_and_tracking(two: dict[str, Any]) -> None:
    twin, chip = two["twin"], two["chip"]
    assert twin.result.passed, twin.result.report()
    assert set(chip.recording.vehicles) == {"quad1", "quad2"}
    for name in ("min_separation_m", "quad1.peak_tilt_deg", "quad2.peak_tilt_deg",
                 "quad1.ground_contact_steps", "quad2.ground_contact_steps"):  # fmt: skip
        assert _criterion(chip, name).ok, chip.result.report()
    assert not two["elf_only"], two["elf_only"]
    # Measured (seed 3): quad1 0.0167 / 0.029 m, 0.16 / 1.08 deg; quad2 0.0140 / 0.025 m,
    # 0.16 / 1.04 deg (position RMS / max, roll-pitch RMS / max). Bounds ~2-3x.
    for v, d in two["diffs"].items():
        assert d["pos_rms_m"] < 0.04 and d["pos_max_m"] < 0.08, (v, d)
        assert d["att_rms_deg"] < 0.4 and d["att_max_deg"] < 2.5, (v, d)


def test_two_vehicles_elfs_pass_the_step_criteria(two: dict[str, Any]) -> None:
    chip = two["chip"]
    failed = [f"{v}.{c}" for v in ("quad1", "quad2") for c in STEP_CRITERIA
              if not _criterion(chip, f"{v}.{c}").ok]  # fmt: skip
    assert not failed, chip.result.report()


# -- static-coupling: two ELFs, coupled ------------------------------------------------------
def test_static_coupling_by_two_elfs_passes_every_criterion(elf: Path) -> None:
    run = _fly("static-coupling", elf)
    twin, chip = run["twin"], run["chip"]
    assert twin.result.passed, twin.result.report()
    # Measured (seed 3): captured 11.53 s after launch (twin 12.83 s, limit 16 s; 15.41 s
    # before the estimator's fix), peak tilt 5.6 deg, the stack down, the chaser 0.15 m above.
    assert chip.result.passed, chip.result.report()
    capture = next(c for c in chip.result.criteria if c.name == "capture_time_s")
    assert capture.value < 14.0  # 2 s inside the limit (the ELF used to be 0.6 s inside)
    # Position differences are large (up to 0.59 m) only because the ELF docks 1.3 s earlier:
    # the two runs are in different phases (approach vs stacked) for those seconds. Roll/pitch
    # 0.35 deg RMS, 1.85 deg max.
    for v, d in run["diffs"].items():
        assert d["att_rms_deg"] < 1.0 and d["att_max_deg"] < 4.0, (v, d)
