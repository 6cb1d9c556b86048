"""A vehicle that goes quiet on an open port is a lost link (`runtime.silence`, `StationCore`):
the firmware hang the ELF's watchdog resets leaves about 0.4 s without frames."""

from __future__ import annotations

import pytest

from groundstation.runtime.silence import FrameWatch
from tests.groundstation.runtime.test_runtime_core import Rig


def test_the_watch_starts_at_the_first_frame_and_reports_each_change_once() -> None:
    w = FrameWatch(0.3)
    assert w.check(10.0) is None  # never heard: waiting, not lost
    assert w.heard(1.0) is None
    assert w.check(1.29) is None  # under the timeout: not yet
    lost = w.check(1.31)
    assert lost is not None and lost.silent and lost.quiet_s == pytest.approx(0.31)
    assert w.check(2.0) is None  # told once
    back = w.heard(2.5)
    assert back is not None and not back.silent and back.quiet_s == pytest.approx(1.5)
    assert w.heard(2.6) is None and w.silences == 1
    w.reset()
    assert w.check(9.0) is None
    with pytest.raises(ValueError, match="positive"):
        FrameWatch(0.0)


def test_a_silent_vehicle_on_an_open_port_shows_as_link_lost_then_up_again() -> None:
    r = Rig()
    r.step()
    r.tlm()
    r.core.drain()
    for _ in range(5):  # 0.25 s of silence: below the 0.3 s timeout
        r.step()
    assert not [e for e in r.core.drain()[0] if "link" in e.message]
    (v,) = r.core.snapshot(r.t, 0.0, 0.0).vehicles
    assert v.link.state == "connected"
    r.step(), r.step()  # 0.35 s
    events = [(e.level, e.message) for e in r.core.drain()[0] if "link" in e.message]
    assert events == [("error", "quad1: link lost (no telemetry for 0.35 s (port open))")]
    (v,) = r.core.snapshot(r.t, 0.0, 0.0).vehicles
    assert v.link.state == "lost" and "port open" in v.link.last_error
    r.step(), r.step()
    assert not [e for e in r.core.drain()[0] if "link" in e.message]  # said once
    r.tlm()  # the vehicle is back (a reboot, say)
    events = [e.message for e in r.core.drain()[0] if "link" in e.message]
    assert events == ["quad1: link up again (telemetry after 0.45 s)"]
    (v,) = r.core.snapshot(r.t, 0.0, 0.0).vehicles
    assert v.link.state == "connected"


def test_a_vehicle_that_never_spoke_is_not_called_lost() -> None:
    r = Rig()
    for _ in range(40):  # 2 s, nothing from the vehicle
        r.step()
    assert not [e for e in r.core.drain()[0] if "link lost" in e.message]


def test_heartbeats_alone_do_not_keep_or_start_the_watch() -> None:
    # a port that echoes the station's own frames (loop://) hears its 1 Hz heartbeats
    r = Rig()
    r.core.drain()
    for _ in range(60):  # 3 s of the station's own frames coming back
        r.step()
        r.core.on_rx(r.t, "quad1", r.core.take_output(r.t, "quad1"))
    assert not [e for e in r.core.drain()[0] if "link" in e.message]
    (v,) = r.core.snapshot(r.t, 0.0, 0.0).vehicles
    assert v.link.state == "connected"
