"""Motion capture through libmotioncapture: the frame and unit conversion, the URL, the threaded
source on libmotioncapture's own `mock` backend and on a fake tracker (a body that vanishes),
and `mock://` end to end through the runtime's input into the station's view."""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import pytest

from groundstation.mocap.errors import MocapError
from groundstation.mocap.libmotioncapture import TrackerSource, parse_tracker_url, to_world
from groundstation.mocap.udp import open_mocap


def quat_z(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))  # (w, x, y, z)


def wait_frames(src: Any, n: int, timeout: float = 5.0) -> list[Any]:
    """Poll `src` until `n` frames came (bounded by `timeout`)."""
    out: list[Any] = []
    end = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < end:
        out += src.poll(time.monotonic())
        time.sleep(0.005)
    return out


# ------------------------------------------------------------------- conversion
@pytest.mark.parametrize("yaw", [0.0, 0.5, -2.0, math.pi / 2])
def test_a_z_up_tracker_maps_unchanged_and_yaw_comes_from_w_x_y_z(yaw: float) -> None:
    pos, psi = to_world((1.0, -2.0, 0.5), quat_z(yaw))
    assert pos == (1.0, -2.0, 0.5)  # metres, x forward, y left, z up: as ours
    assert psi == pytest.approx(yaw)


def test_quaternion_order_matters_x_y_z_w_would_be_wrong() -> None:
    w, x, y, z = quat_z(math.pi / 2)
    _, right = to_world((0, 0, 0), (w, x, y, z))
    _, wrong = to_world((0, 0, 0), (x, y, z, w))  # the x, y, z, w order read as w, x, y, z
    assert right == pytest.approx(math.pi / 2) and wrong != pytest.approx(math.pi / 2)


def test_roll_and_pitch_do_not_leak_into_yaw() -> None:
    r = 0.3  # a roll of 0.3 rad about x, then a yaw of 0.7 about z: q = qz ⊗ qx
    qx = (math.cos(r / 2), math.sin(r / 2), 0.0, 0.0)
    qz = quat_z(0.7)
    w1, x1, y1, z1 = qz
    w2, x2, y2, z2 = qx
    q = (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
         w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)  # fmt: skip
    assert to_world((0, 0, 0), q)[1] == pytest.approx(0.7)


def test_a_y_up_tracker_is_rotated_to_z_up() -> None:
    # OptiTrack's default: y up. A body 1.2 m up, 0.5 m along the tracker's z, turned 0.4 rad
    # about the tracker's up axis (y).
    q_about_y = (math.cos(0.2), 0.0, math.sin(0.2), 0.0)
    pos, yaw = to_world((1.0, 1.2, 0.5), q_about_y, up="y")
    assert pos == pytest.approx((1.0, -0.5, 1.2))
    assert yaw == pytest.approx(0.4)


def test_urls() -> None:
    assert parse_tracker_url("vicon://192.168.1.10") == ("vicon", {"hostname": "192.168.1.10"}, "z")
    kind, cfg, up = parse_tracker_url("qualisys://10.0.0.2?port=22223&up=y")
    assert (kind, cfg, up) == ("qualisys", {"hostname": "10.0.0.2", "port": "22223"}, "y")
    assert parse_tracker_url("mock://?frequency=50")[1] == {"frequency": "50"}
    for bad in ("vicon://", "phasespace://x", "optitrack://h?up=x"):
        with pytest.raises(MocapError):
            parse_tracker_url(bad)
    with pytest.raises(MocapError, match="udp://HOST:PORT"):
        open_mocap("tcp://x:1", {1: "quad1"})


# ------------------------------------------------------------------- libmotioncapture's mock
def test_libmotioncaptures_mock_backend_through_the_source() -> None:
    pytest.importorskip("motioncapture")
    url = "mock://?rigid_bodies=cf1(1,2,0.5,0.7071068,0,0,0.7071068);other(0,0,0,1,0,0,0)&frequency=100"
    src = open_mocap(url, {1: "quad1"}, {"cf1": "quad1"})
    assert isinstance(src, TrackerSource)
    try:
        frames = wait_frames(src, 5)
        assert len(frames) >= 5 and {n for n, _ in frames} == {"quad1"}
        f = frames[-1][1]
        assert f.position == pytest.approx((1.0, 2.0, 0.5))
        assert f.yaw == pytest.approx(math.pi / 2, abs=1e-6)
        assert src.unknown_bodies == {"other"}
        # capture times on the caller's clock, one per frame at the tracker's rate
        ts = [fr.t for _, fr in frames]
        assert all(b > a for a, b in itertools.pairwise(ts))
        assert abs(ts[-1] - time.monotonic()) < 0.5
    finally:
        src.close()


def test_a_tracker_that_cannot_connect_is_an_error() -> None:
    def refuse(kind: str, cfg: Mapping[str, str]) -> Any:
        raise RuntimeError("Unknown motion capture type!")

    with pytest.raises(MocapError, match="cannot connect to vicon://nowhere"):
        TrackerSource("vicon://nowhere", {"quad1": "quad1"}, connect=refuse)


# ------------------------------------------------------------------- a fake tracker
@dataclass
class _Q:
    w: float
    x: float
    y: float
    z: float


@dataclass
class _Body:
    name: str
    position: tuple[float, float, float]
    rotation: _Q


class FakeTracker:
    """libmotioncapture's interface: blocking `waitForNextFrame`, `rigidBodies` by name; the
    test decides which bodies are seen."""

    def __init__(self) -> None:
        self.seen = {"quad1": True, "quad2": True}

    def waitForNextFrame(self) -> None:
        time.sleep(0.01)

    @property
    def rigidBodies(self) -> dict[str, _Body]:
        return {
            n: _Body(n, (float(i), 0.0, 1.0), _Q(1.0, 0.0, 0.0, 0.0))
            for i, n in enumerate(self.seen) if self.seen[n]
        }  # fmt: skip


def test_a_body_that_stops_being_seen_sends_no_frames_and_comes_back() -> None:
    fake = FakeTracker()
    src = TrackerSource("vicon://fake", {"quad1": "quad1", "quad2": "quad2"},
                        connect=lambda k, c: fake)  # fmt: skip
    try:
        frames = wait_frames(src, 6)
        assert {n for n, _ in frames} == {"quad1", "quad2"}
        fake.seen["quad2"] = False
        time.sleep(0.05)
        src.poll(time.monotonic())
        later = wait_frames(src, 5)
        assert later and {n for n, _ in later} == {"quad1"}
        fake.seen["quad2"] = True
        back = wait_frames(src, 10)
        assert "quad2" in {n for n, _ in back}
    finally:
        src.close()


class SteppedTracker(FakeTracker):
    """A tracker whose frames the test releases one at a time (`go`), on a fake clock."""

    def __init__(self) -> None:
        super().__init__()
        self.seen = {"quad1": True}
        self.go = threading.Semaphore(0)
        self.taken = threading.Semaphore(0)

    def waitForNextFrame(self) -> None:
        self.go.acquire()
        self.taken.release()


def test_frame_times_never_go_back_when_the_poll_delay_shrinks() -> None:
    """Frames stamped at 0, 10, 20, 30 ms (the tracker thread's clock) and polled 50 ms late,
    then 1 ms late: the clock envelope drops by 49 ms, which alone would map the third frame
    to 21 ms, before the second's 60 ms. Times stay increasing, held just after the last."""
    fake = SteppedTracker()
    stamps = iter([0.0, 0.010, 0.020, 0.030])
    src = TrackerSource("vicon://fake", {"quad1": "quad1"}, connect=lambda k, c: fake,
                        clock=lambda: next(stamps))  # fmt: skip
    try:
        out = []
        for stamp, delay in ((0.0, 0.050), (0.010, 0.050), (0.020, 0.001), (0.030, 0.001)):
            fake.go.release()
            assert fake.taken.acquire(timeout=5)
            deadline = time.monotonic() + 5
            got: list[tuple[str, Any]] = []
            while not got and time.monotonic() < deadline:
                got = src.poll(stamp + delay)
                time.sleep(0.001)
            assert len(got) == 1
            out.append(got[0][1].t)
        assert all(b > a for a, b in itertools.pairwise(out)), out
        # the third and fourth (mapped 21 and 31 ms) are held just after the second's 60 ms
        assert out[:2] == pytest.approx([0.050, 0.060])
        assert out[2:] == pytest.approx([0.060001, 0.060002], abs=1e-9)
        assert src.held_frames == 2
    finally:
        fake.go.release()
        src.close()


def test_mock_end_to_end_through_the_runtime_input(tmp_path: Any) -> None:
    """`--mocap mock://…`: the runtime's own source and input path put the body in the station's
    view (position, yaw, age) as the TUI shows it."""
    pytest.importorskip("motioncapture")
    from groundstation.runtime.settings import RuntimeSettings
    from groundstation.runtime.shell import Runtime, RuntimeOptions
    from groundstation.runtime.vehicle import VehiclePort
    from groundstation.station.config import default_vehicles

    (cfg,) = default_vehicles(1)
    opts = RuntimeOptions(
        vehicles=(cfg,),
        links=(VehiclePort("quad1", "loop://"),),
        mocap_url="mock://?rigid_bodies=cf_body_1(0.5,-0.25,0.02,0.9238795,0,0,0.3826834)",
        mocap_bodies=(("cf_body_1", "quad1"),),
        settings=RuntimeSettings(scheduling="normal"),
        log_path=str(tmp_path / "gs.mcap"),
    )
    rt = Runtime(opts)
    try:
        end = time.monotonic() + 5.0
        view = None
        while time.monotonic() < end:
            rt.io.handle_input(0.02)
            view = rt.core.snapshot(rt.now()).vehicles[0]
            if view.position is not None:
                break
        assert view is not None and view.position == pytest.approx((0.5, -0.25, 0.02), abs=1e-6)
        assert view.yaw == pytest.approx(math.pi / 4, abs=1e-6)
        assert view.mocap_age_s is not None and view.mocap_age_s < 0.1
    finally:
        rt.lifecycle.stop("test")
        rt._finish(None)
