"""The motion capture frame rate in the vehicle view (issue 13, "data age and rate in the TUI"):
StationCore counts frames as they arrive (`on_mocap`) and the view reports frames/s over the
last second. Time is an argument: frames are fed with explicit times."""

from __future__ import annotations

import pytest

from groundstation.bus import VehicleView
from groundstation.mocap.frame import MocapFrame
from groundstation.runtime.core import StationCore
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.vehicle import VehiclePort
from groundstation.station.config import default_vehicles


def core(n: int = 1) -> StationCore:
    cfgs = default_vehicles(n)
    links = tuple(VehiclePort(c.name, f"loop://{c.name}", "v2") for c in cfgs)
    c = StationCore(cfgs, links, RuntimeSettings())
    for cfg in cfgs:
        c.on_link(0.0, cfg.name, "connected", "test")
    return c


def feed(c: StationCore, name: str, t0: float, t1: float, hz: float) -> float:
    """Frames of `name` at `hz` from t0 up to t1 (exclusive); returns the last frame's time."""
    k, t = 0, t0
    while t < t1 - 1e-9:
        c.on_mocap(t, name, MocapFrame(t, (0.0, 0.0, 0.0), 0.0))
        k += 1
        t = t0 + k / hz
    return t0 + (k - 1) / hz


def view(c: StationCore, t: float, name: str = "quad1") -> VehicleView:
    return next(v for v in c.snapshot(t, 0.0, 0.0).vehicles if v.name == name)


def test_no_frame_yet_is_no_rate() -> None:
    c = core()
    assert view(c, 1.0).mocap_rate_hz is None


def test_100_frames_per_second_in_is_about_100_hz_in_the_view() -> None:
    c = core(2)
    last = feed(c, "quad1", 0.0, 3.0, 100.0)
    feed(c, "quad2", 0.0, 3.0, 50.0)
    assert view(c, last).mocap_rate_hz == pytest.approx(100.0, abs=1.0)
    assert view(c, last, "quad2").mocap_rate_hz == pytest.approx(50.0, abs=1.0)  # per vehicle
    # the ticks' snapshot between frames: still about 100 Hz
    assert view(c, last + 0.005).mocap_rate_hz == pytest.approx(100.0, abs=1.0)


def test_the_rate_follows_the_feed_over_the_last_second() -> None:
    c = core()
    last = feed(c, "quad1", 0.0, 2.0, 100.0)
    last = feed(c, "quad1", last + 0.04, 4.0, 25.0)  # the tracker slows to 25 Hz
    assert view(c, last).mocap_rate_hz == pytest.approx(25.0, abs=1.0)
    # a dropout: half a second unseen is half the frames, a second and more is none
    assert view(c, last + 0.5).mocap_rate_hz == pytest.approx(12.0, abs=1.5)
    v = view(c, last + 1.5)
    assert v.mocap_rate_hz == 0.0 and v.mocap_age_s == pytest.approx(1.5)
    # seen again: counting restarts from the new frames
    last = feed(c, "quad1", last + 1.5, last + 2.5, 100.0)
    assert view(c, last).mocap_rate_hz == pytest.approx(100.0, abs=1.0)


def test_unknown_names_count_nothing() -> None:
    c = core()
    feed(c, "nobody", 0.0, 1.0, 100.0)
    assert view(c, 1.0).mocap_rate_hz is None
