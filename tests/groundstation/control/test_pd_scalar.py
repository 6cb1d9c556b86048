"""The 20 Hz loop's scalar PD (`pd_acceleration3`, `floats3`) against the array expression it
replaced, bit for bit: ``kp * guard(pos_sp − pos) + kd * guard(vel_sp − vel) + guard(acc_ff)``
with ``guard = clip(·, ±NUMERIC_GUARD)`` on float64 arrays, and `as_vec3`'s checks."""

from __future__ import annotations

import numpy as np
import pytest

from groundstation.control.errors import ControlError
from groundstation.control.pd import (
    NUMERIC_GUARD,
    PDGains,
    as_vec3,
    floats3,
    pd_acceleration,
    pd_acceleration3,
)


def reference(gains: PDGains, pos, vel, pos_sp, vel_sp, acc_ff) -> np.ndarray:  # type: ignore[no-untyped-def]
    with np.errstate(over="ignore"):
        e_pos = np.clip(as_vec3(pos_sp) - as_vec3(pos), -NUMERIC_GUARD, NUMERIC_GUARD)
        e_vel = np.clip(as_vec3(vel_sp) - as_vec3(vel), -NUMERIC_GUARD, NUMERIC_GUARD)
    ff = np.clip(as_vec3(acc_ff), -NUMERIC_GUARD, NUMERIC_GUARD)
    kp = np.asarray(gains.kp, dtype=np.float64)
    kd = np.asarray(gains.kd, dtype=np.float64)
    return kp * e_pos + kd * e_vel + ff


def test_the_scalar_pd_is_the_array_expression_bit_for_bit() -> None:
    rng = np.random.default_rng(11)
    gains = PDGains(kp=(2.0, 2.0, 2.0), kd=(1.7, 1.7, 2.4))
    big = 0.9 * np.finfo(float).max  # sp − measured overflows to ±inf: guarded
    cases = [rng.normal(0, s, (5, 3)) for s in (1e-3, 1.0, 1e3, 1e12) for _ in range(50)]
    cases.append(np.array([[big] * 3, [-big] * 3, [0.0, -0.0, 1.0], [-big, big, 0.0], [1, 2, 3]]))
    for c in cases:
        pos, vel, pos_sp, vel_sp, ff = (c[i] for i in range(5))
        for kinds in (np.asarray, tuple, list):  # the inputs the loop and its callers pass
            args = [kinds(x) for x in (pos, vel, pos_sp, vel_sp, ff)]
            want = reference(gains, *args)
            got = pd_acceleration3(gains, *args)
            assert np.array_equal(np.array(got), want) and np.array_equal(
                np.signbit(got), np.signbit(want)
            )
            assert np.array_equal(pd_acceleration(gains, *args), want)
    # scalar set points and feed-forward broadcast as before
    want = reference(gains, (1, 2, 3), (0, 0, 0), (1, 2, 4), 0.5, 2)
    assert np.array_equal(
        np.array(pd_acceleration3(gains, (1, 2, 3), (0, 0, 0), (1, 2, 4), 0.5, 2)), want
    )


@pytest.mark.parametrize(
    "value",
    [(1.0, float("nan"), 0.0), [float("inf"), 0, 0], np.array([1.0, 2.0, np.nan]), float("nan"),
     (1.0, 2.0), (1.0, 2.0, 3.0, 4.0)],
)  # fmt: skip
def test_floats3_refuses_what_as_vec3_refuses(value: object) -> None:
    with pytest.raises(ControlError):
        as_vec3(value)  # type: ignore[arg-type]
    with pytest.raises(ControlError):
        floats3(value)  # type: ignore[arg-type]


def test_floats3_gives_as_vec3s_values() -> None:
    for v in ((1, 2, 3), [0.5, -0.0, 1e300], np.array([1.0, 2.0, 3.0]), 4, 2.5,
              np.array([1, 2, 3], dtype=np.int32), np.float32(1.5)):  # fmt: skip
        assert floats3(v) == tuple(as_vec3(v).tolist())  # type: ignore[arg-type]
