"""The twin's clamps written as comparisons (`autopilot._clip`, `autopilot._reading`) give what
the builtins they replaced give, ``min(max(x, lo), hi)`` and ``min(max(_finite(x), -g), g)``,
to the bit: signed zeros, the limits themselves, just inside and outside, infinities, NaN."""

from __future__ import annotations

import math
import struct

import pytest

from firmware_emu.autopilot.autopilot import _clip, _finite, _reading


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


LIMITS = [math.pi / 2, math.radians(2000.0), math.radians(30.0), 0.025]


def _around(lim: float) -> list[float]:
    return [
        0.0,
        -0.0,
        lim,
        -lim,
        math.nextafter(lim, 0.0),
        math.nextafter(lim, math.inf),
        math.nextafter(-lim, 0.0),
        math.nextafter(-lim, -math.inf),
        0.5 * lim,
        -3.0 * lim,
        1e300,
        -1e-300,
    ]


@pytest.mark.parametrize("lim", LIMITS)
def test_clip_equals_min_of_max(lim: float) -> None:
    for x in [*_around(lim), math.inf, -math.inf, math.nan]:
        assert _bits(_clip(x, -lim, lim)) == _bits(min(max(x, -lim), lim)), x
        assert _bits(_clip(x, 0.0, lim)) == _bits(min(max(x, 0.0), lim)), x


@pytest.mark.parametrize("lim", LIMITS)
def test_reading_equals_min_of_max_of_finite(lim: float) -> None:
    for x in [*_around(lim), math.inf, -math.inf, math.nan]:
        assert _bits(_reading(x, lim)) == _bits(min(max(_finite(x), -lim), lim)), x
