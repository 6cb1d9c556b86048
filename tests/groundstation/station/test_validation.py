"""Set-point validation: finite numbers, the geofence, the ground; messages say what is wrong."""

from __future__ import annotations

import math

import pytest

from groundstation.station.errors import ValidationError
from groundstation.station.validation import Geofence, validate_target

FENCE = Geofence((-2.0, 2.0), (-1.0, 3.0), (0.0, 2.0))


def test_a_set_point_inside_the_fence_comes_back_as_floats() -> None:
    pos, yaw = validate_target((1, 2, 0.5), 0.3, FENCE)
    assert pos == (1.0, 2.0, 0.5) and yaw == 0.3
    assert validate_target((2.0, -1.0, 0.0), 0.0, FENCE)[0] == (2.0, -1.0, 0.0)  # edges count


@pytest.mark.parametrize(
    ("pos", "yaw", "words"),
    [
        ((0.0, 0.0, -0.01), 0.0, ["z = -0.01 m", "below the ground", ">= 0"]),
        ((2.5, 0.0, 1.0), 0.0, ["x = 2.50 m", "geofence", "x -2…2 m"]),
        ((0.0, -1.5, 1.0), 0.0, ["y = -1.50 m", "y -1…3 m"]),
        ((0.0, 0.0, 2.2), 0.0, ["z = 2.20 m", "z 0…2 m"]),
        ((math.nan, 0.0, 1.0), 0.0, ["x = nan", "finite"]),
        ((0.0, math.inf, 1.0), 0.0, ["y = inf", "finite"]),
        ((0.0, 0.0, 1.0), math.nan, ["yaw", "finite"]),
        ((0.0, 0.0), 0.0, ["x, y, z", "2 numbers"]),
        (("a", 0.0, 1.0), 0.0, ["numbers"]),
    ],
)
def test_a_refused_set_point_says_why(pos: tuple, yaw: float, words: list[str]) -> None:
    with pytest.raises(ValidationError) as e:
        validate_target(pos, yaw, FENCE)
    for w in words:
        assert w in str(e.value)


def test_geofence_parse_and_bad_fences() -> None:
    f = Geofence.parse("-1,1,-2,2,0,3")
    assert f == Geofence((-1.0, 1.0), (-2.0, 2.0), (0.0, 3.0))
    assert "z 0…3 m" in f.describe()
    with pytest.raises(ValueError, match="six"):
        Geofence.parse("1,2,3")
    with pytest.raises(ValueError, match="numbers"):
        Geofence.parse("a,b,c,d,e,f")
    with pytest.raises(ValueError, match="lo < hi"):
        Geofence((1.0, -1.0))
    with pytest.raises(ValueError, match="ground"):
        Geofence(z=(-1.0, 2.0))


def test_geofence_clamp_keeps_a_margin_inside_every_side() -> None:
    from groundstation.station.validation import Geofence

    fence = Geofence()
    assert fence.clamp((5.0, -4.0, 1.0), 0.3) == (2.7, -2.7, 1.0)
    assert fence.clamp((0.1, 0.2, 9.0)) == (0.1, 0.2, 2.5)
    assert fence.clamp((0.0, 0.0, -1.0), 0.3) == (0.0, 0.0, 0.3)
