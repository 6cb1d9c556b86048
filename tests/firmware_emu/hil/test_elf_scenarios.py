"""The thesis's flights in lockstep, flown by the test ELF under simavr against the firmware twin
on the same seed (one chip per vehicle): `point-to-point` (one ELF), `two-vehicles` and
`static-coupling` (two ELFs, one thread each). Every run prints its criteria, twin and ELF side
by side, and the ELF's trajectory against the twin's (RMS and max position and attitude
difference); the criteria are the scenario's own (firmware_emu/scenarios/), never loosened.

Twin and ELF fly `tests.support.hil.short_calibration(spec)`: the test ELF's 2 s calibration for
both, the IMU bias settling in proportion (as test_vehicle.py's hover does).

Finding (measured, seed 3): the ELF fails the step criteria of `point-to-point` and
`two-vehicles` that the twin passes (overshoot 29-35 % vs the limit 25 %, settling 7.7-7.9 s vs
6 s, steady error 6.6-10.8 cm vs 3 cm), while `hover` and `static-coupling` pass. The cause is
the firmware's attitude estimator, not timing or the harness: its complementary filter
(core/estimator.h, tau = 1 s) pulls the tilt towards the accelerometer's -f/g whenever |f| is
within 0.8-1.2 g, but in flight a multirotor's accelerometer reads the thrust's specific force,
along body z whatever the tilt (firmware_emu/hil/imu.py models exactly that): during a leg the
estimate shrinks towards level (telemetry attitude / truth = 0.80 at tilts over 3 deg), the
vehicle tilts further than the ground station asked, overshoots, and the estimate's error
decays only with tau. The twin's IMU model hands out truth + bias + noise, which no real
estimator sees. Shown by a counterfactual: the same ELF fed a gravity-only accelerometer passes
point-to-point (overshoot 11.1 %, settling 3.23 s, steady 1.3 cm) and tracks the twin to 1.6 cm
RMS. Those ELF criteria are `xfail(strict=True)`: they turn into failures once the firmware's
estimator is fixed, so that this file is updated then.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.support.hil import (
    criteria_table,
    difference,
    fly_twin_and_elf,
    short_cal_elf,
    short_calibration,
)

pytestmark = pytest.mark.slow

SEED = 3
ESTIMATOR = (
    "the firmware's complementary filter (core/estimator.h, tau 1 s) is pulled towards level "
    "by the thrust's specific force in accelerated flight (see the module docstring); a "
    "gravity-only accelerometer makes the ELF pass"
)
STEP_CRITERIA = ("max_overshoot_pct", "max_settling_s", "max_steady_error_m")


@pytest.fixture(scope="module")
def elf() -> Path:
    return short_cal_elf()


def _fly(name: str, elf: Path) -> dict[str, Any]:
    from firmware_emu.scenarios import get_scenario

    spec = short_calibration(get_scenario(name))
    twin, chip, wall_twin, wall_elf = fly_twin_and_elf(spec, elf, SEED)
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


# -- point-to-point: one ELF ----------------------------------------------------------------
@pytest.fixture(scope="module")
def p2p(elf: Path) -> Iterator[dict[str, Any]]:
    yield _fly("point-to-point", elf)


def test_point_to_point_twin_passes_and_the_elf_tracks_it(p2p: dict[str, Any]) -> None:
    assert p2p["twin"].result.passed, p2p["twin"].result.report()
    d = p2p["diffs"]["quad1"]
    # Measured (seed 3): position RMS 0.157 m, max 0.471 m; roll/pitch RMS 2.53 deg, max
    # 6.31 deg; yaw max 0.41 deg. Bounds ~2x. Almost all of it is the estimator's tilt error
    # during the legs (with a gravity-only accelerometer: 0.016 m RMS, 0.13 deg RMS).
    assert d["pos_rms_m"] < 0.35 and d["pos_max_m"] < 0.9
    assert d["att_rms_deg"] < 5.0 and d["att_max_deg"] < 12.0 and d["yaw_max_deg"] < 2.0


def test_point_to_point_elf_keeps_tilt_and_ground_criteria(p2p: dict[str, Any]) -> None:
    chip = p2p["chip"]
    for name in ("quad1.peak_tilt_deg", "quad1.ground_contact_steps"):
        assert _criterion(chip, name).ok, chip.result.report()


@pytest.mark.xfail(strict=True, reason=ESTIMATOR)
def test_point_to_point_elf_passes_the_step_criteria(p2p: dict[str, Any]) -> None:
    chip = p2p["chip"]
    failed = [f"quad1.{c}" for c in STEP_CRITERIA if not _criterion(chip, f"quad1.{c}").ok]
    assert not failed, chip.result.report()


# -- two-vehicles: two ELFs ------------------------------------------------------------------
@pytest.fixture(scope="module")
def two(elf: Path) -> Iterator[dict[str, Any]]:
    yield _fly("two-vehicles", elf)


def test_two_vehicles_by_two_elfs_separation_tilt_ground_and_tracking(two: dict[str, Any]) -> None:
    twin, chip = two["twin"], two["chip"]
    assert twin.result.passed, twin.result.report()
    assert set(chip.recording.vehicles) == {"quad1", "quad2"}
    for name in ("min_separation_m", "quad1.peak_tilt_deg", "quad2.peak_tilt_deg",
                 "quad1.ground_contact_steps", "quad2.ground_contact_steps"):  # fmt: skip
        assert _criterion(chip, name).ok, chip.result.report()
    # only the step criteria differ (the estimator, as in point-to-point)
    assert all(n.split(".", 1)[1] in STEP_CRITERIA for n in two["elf_only"]), two["elf_only"]
    # Measured (seed 3): quad1 0.127 / 0.321 m, 2.23 / 5.17 deg; quad2 0.132 / 0.356 m,
    # 2.40 / 6.04 deg (position RMS / max, roll-pitch RMS / max). Bounds ~2x.
    for v, d in two["diffs"].items():
        assert d["pos_rms_m"] < 0.3 and d["pos_max_m"] < 0.75, (v, d)
        assert d["att_rms_deg"] < 5.0 and d["att_max_deg"] < 12.0, (v, d)


@pytest.mark.xfail(strict=True, reason=ESTIMATOR)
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
    # Measured (seed 3): captured, capture 15.41 s after launch (twin 12.83 s, limit 16 s),
    # peak tilt 6.0 deg, the stack down (target z 4e-5 m), the chaser 0.15 m above it.
    assert chip.result.passed, chip.result.report()
    # Position differences are large (up to 0.93 m) only because the ELF docks 2.6 s later:
    # the two runs are in different phases (approach vs stacked) for those seconds.
    for v, d in run["diffs"].items():
        assert d["att_rms_deg"] < 2.0 and d["att_max_deg"] < 5.0, (v, d)
