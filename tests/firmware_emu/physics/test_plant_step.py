"""`Plant.step` (pulses → rotor speeds inside the compiled call) against the two-step path it
replaced, `step_omega(omega_from_pulses(...))`: the same state to the bit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from firmware_emu.physics.dynamics import Plant
from firmware_emu.physics.vehicles import HORC250, LUUKKONEN2011, VehicleParams


def _pulse_sequence(params: VehicleParams, n: int, seed: int) -> list[tuple[float, ...]]:
    """Pulses below idle, in range, above full throttle, at the limits, and a NaN."""
    rng = np.random.default_rng(seed)
    m = params.motor
    lo, hi = m.pulse_min_us - 200.0, m.pulse_max_us + 200.0
    seq = [tuple(float(x) for x in rng.uniform(lo, hi, params.n_rotors)) for _ in range(n)]
    seq[3] = (m.pulse_min_us, m.pulse_max_us, m.pulse_min_us - 1.0, m.pulse_max_us + 1.0)
    seq[7] = (math.nan, m.pulse_min_us, m.pulse_max_us, 1500.0)
    return seq


@pytest.mark.parametrize(
    "params",
    [
        HORC250,
        LUUKKONEN2011,
        dataclasses.replace(
            HORC250,
            name="horc250-no-lag",
            motor=dataclasses.replace(HORC250.motor, time_constant_s=0.0),
        ),
    ],
    ids=["horc250 (lag)", "luukkonen2011", "no motor lag"],
)
def test_step_equals_step_omega_of_omega_from_pulses_bit_for_bit(params: VehicleParams) -> None:
    a = Plant(params, Plant.hover_state(params, 0.02))  # near the ground: contacts happen
    b = Plant(params, Plant.hover_state(params, 0.02))
    a.f_ext = b.f_ext = np.array([0.3, -0.2, 0.1])
    a.thrust_factor = b.thrust_factor = np.array([1.0, 0.9, 0.95, 1.0])
    nan_ticks = 0
    for k, pulses in enumerate(_pulse_sequence(params, 300, seed=5)):
        if k == 8:  # after the NaN pulse: start again from a finite state
            nan_ticks = int(np.isnan(a.state).any())
            a.state = b.state = Plant.hover_state(params, 0.5)
        a.step(pulses, 0.005)
        b.step_omega(b.omega_from_pulses(pulses), 0.005)
        assert a.state.tobytes() == b.state.tobytes(), f"tick {k}: {a.state} != {b.state}"
        assert a.contact == b.contact
        assert a.t == b.t
    assert a.contact.steps > 0  # the ground was hit, so its projection was compared too
    assert nan_ticks == 1  # a NaN pulse propagates as numpy's clamp lets it


def test_step_refuses_a_duration_that_is_not_a_multiple_of_dt() -> None:
    p = Plant(HORC250, Plant.hover_state(HORC250, 1.0))
    p.step((HORC250.hover_pulse_us,) * 4, 0.005)
    with pytest.raises(ValueError, match="not a multiple"):
        p.step((HORC250.hover_pulse_us,) * 4, 0.0015)
