"""Differential: the C attitude controller (P -> PI, anti-windup, mixer) against the twin's
AttitudeController, driven with identical (float32-representable) randomised inputs.

Tolerance is float32's: the C side computes in single precision, the twin in double, so
outputs of ~1500 µs agree to a few float32 ulps (2e-3 µs allowed, 4.5e-4 µs seen), the
integrators to 1e-4 µs, and the saturation flags exactly.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import qlcore

from firmware_emu.autopilot.control import AttitudeController
from firmware_emu.autopilot.params import AutopilotParams, autopilot_params_for
from firmware_emu.physics.vehicles import HORC250, LUUKKONEN2011, Rotor, mixer_imu, x_rotors

PULSE_TOL_US = 2e-3
INTEGRATOR_TOL_US = 1e-4


def f32(a: object) -> list[float]:
    return [float(np.float32(x)) for x in np.atleast_1d(np.asarray(a, dtype=float))]


class DivergenceError(AssertionError):
    pass


def run_pair(
    params_py: AutopilotParams,
    params_c: AutopilotParams,
    seed: int,
    sequences: int,
    steps: int,
    thrust_range: tuple[float, float] = (1000.0, 2100.0),
) -> int:
    """Drive both controllers with the same random inputs; raise DivergenceError on a difference."""
    rng = np.random.default_rng(seed)
    n = 0
    for s in range(sequences):
        py, cc = AttitudeController(params_py), qlcore.Controller(params_c)
        for k in range(steps):
            sp = f32(rng.uniform(-1, 1, 3) * [0.6, 0.6, 4.0])
            att = f32(rng.uniform(-1, 1, 3) * [0.6, 0.6, 3.5])
            rates = f32(rng.normal(0.0, 1.5, 3))
            thrust = f32(rng.uniform(*thrust_range))[0]
            dt = f32(rng.uniform(0.003, 0.007))[0]
            a = py.update(sp, att, rates, thrust, dt)
            b = cc.update(sp, att, rates, thrust, dt)
            integ, rate_sp, cmd, sat = cc.state()
            dp = max(abs(x - y) for x, y in zip(a, b, strict=True))
            di = max(abs(x - y) for x, y in zip(py.integrators_us, integ, strict=True))
            dr = max(abs(x - y) for x, y in zip(py.rate_setpoint, rate_sp, strict=True))
            du = max(abs(x - y) for x, y in zip(py.command_us, cmd, strict=True))
            if (
                dp > PULSE_TOL_US
                or di > INTEGRATOR_TOL_US
                or dr > 1e-5
                or du > PULSE_TOL_US
                or py.saturated != sat
            ):
                raise DivergenceError(
                    f"sequence {s} step {k}: pulses {a} vs {b} (max diff {dp:.3g} µs), "
                    f"integrators {py.integrators_us} vs {integ}, "
                    f"saturated {py.saturated} vs {sat}, "
                    f"rate setpoint diff {dr:.3g}, command diff {du:.3g}"
                )
            n += 1
    return n


HORC = autopilot_params_for(HORC250)


@pytest.mark.slow  # 24,000 random updates
def test_controller_matches_the_twin_over_random_inputs() -> None:
    assert run_pair(HORC, HORC, seed=1, sequences=120, steps=200) == 24_000


def test_controller_matches_the_twin_in_heavy_saturation() -> None:
    # collective at the limits: motor saturation, conditional integration, integrator clamp
    run_pair(HORC, HORC, seed=2, sequences=40, steps=200, thrust_range=(1050.0, 1150.0))
    run_pair(HORC, HORC, seed=3, sequences=40, steps=200, thrust_range=(1900.0, 2100.0))


@pytest.mark.parametrize(
    "rotors",
    [x_rotors(0.125), LUUKKONEN2011.rotors],
    ids=["x-frame", "luukkonen-plus"],
)
def test_controller_matches_with_other_mixers(rotors: tuple[Rotor, ...]) -> None:
    mix = tuple(tuple(float(c) for c in row) for row in mixer_imu(rotors))
    p = replace(HORC, mixer=mix)
    run_pair(p, p, seed=4, sequences=20, steps=100)


def test_controller_matches_with_non_unit_mixer_coefficients() -> None:
    # the C mixer skips 0 and adds +-1 terms; other coefficients take the multiply path
    mix = ((0.0, 0.7, 1.0), (0.7, 0.0, -0.9), (0.0, -0.7, 1.0), (-0.7, 0.0, -0.9))
    p = replace(HORC, mixer=mix)
    run_pair(p, p, seed=5, sequences=20, steps=100)


def test_non_finite_collective_saturates_both_the_same_way() -> None:
    for thrust in (math.nan, math.inf, -math.inf):
        py, cc = AttitudeController(HORC), qlcore.Controller(HORC)
        args = ([0.1, -0.1, 0.2], [0.0, 0.0, 0.0], [0.0, 0.1, 0.0], thrust, 0.005)
        assert py.update(*args) == pytest.approx(cc.update(*args), abs=PULSE_TOL_US)
        assert py.saturated and cc.state()[3]
        assert py.integrators_us == pytest.approx(list(cc.integrators_us), abs=INTEGRATOR_TOL_US)


def test_a_perturbed_gain_on_the_c_side_only_is_caught() -> None:
    """Deliberate disagreement (in the fixture, not the sources): the rate P gain passed to the
    C controller is 1 % high. The differential comparison must flag it."""
    kp = HORC.rate_p_us
    perturbed = replace(HORC, rate_p_us=(kp[0] * 1.01, kp[1], kp[2]))
    with pytest.raises(DivergenceError, match="sequence 0 step"):
        run_pair(HORC, perturbed, seed=1, sequences=5, steps=50)
