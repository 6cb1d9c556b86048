"""The motion capture dropout policy end to end, over ptys (issue 13): the real emulator
subprocess, the runtime in its own process, and a UDP relay between the emulator's
motion-capture feed and the runtime's socket that the test pauses (frames read and dropped,
as a tracker that stops seeing the body sends none). No emulator change is needed.

One vehicle hovers at 1 m and is sent on to a goto target; then

1. a 0.4 s pause (more than `hold_after_s` 0.2 s, less than `land_after_s`, the runtime's
   `mocap_timeout_s`, set to 0.6 s here so that a loaded machine's stalls cannot cross it): the
   station holds (its mode, the event) and, the feed back, stays holding where it was: it does
   not fly on to the stale target;
2. a 1.2 s pause: the station lands and stops its set points; the vehicle's own link-loss
   failsafe (level and descend, 0.5 s after the last set point) shows in telemetry; the feed
   back, set points resume, the landing goes on under control and the vehicle ends on the
   ground, disarmed.

Every wait is bounded by its own condition and timeout (the machine may be loaded).
"""

from __future__ import annotations

import contextlib
import math
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import pytest

from groundstation.bus import (
    EventRecord,
    RequestResult,
    SetTarget,
    Snapshot,
    UiRequest,
    VehicleView,
)
from groundstation.headless.run import run_script
from groundstation.headless.script import parse_script
from groundstation.mcaplog.reader import read_messages
from groundstation.runtime.emulator import Emulator, EmulatorOptions, free_udp_port
from groundstation.runtime.process import RuntimeProcess
from groundstation.runtime.settings import RuntimeSettings

pytestmark = [pytest.mark.slow, pytest.mark.e2e]

POLL_S = 0.02
TARGET = (2.0, 0.0, 1.0)  # the goto the vehicle is on when its body is first lost [m]

HOVER = """
wait ready quad1 timeout=60
arm quad1
goto quad1 0 0 1
wait reached quad1 tol=0.15 for=1 timeout=40
"""


class MocapRelay:
    """UDP from the emulator's mocap port to the runtime's; `pause` drops what arrives.

    The relay times a pause itself (its own thread, monotonic clock), so a 0.4 s pause is
    0.4 s of frames not forwarded whatever the test's thread is doing.
    """

    def __init__(self) -> None:
        self.rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rx.bind(("127.0.0.1", 0))
        self.rx.settimeout(0.005)
        self.in_port = int(self.rx.getsockname()[1])  # where the emulator sends
        self.out_port = free_udp_port()  # where the runtime listens
        self.tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.lock = threading.Lock()
        self._until: float | None = None  # paused until (monotonic), math.inf: until resumed
        self.forwarded = 0
        self.dropped = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    @property
    def url(self) -> str:
        return f"udp://127.0.0.1:{self.out_port}"

    def _paused(self, now: float) -> bool:
        with self.lock:
            if self._until is not None and now >= self._until:
                self._until = None
            return self._until is not None

    def _run(self) -> None:
        while not self.stop.is_set():
            try:
                data = self.rx.recv(4096)
            except (TimeoutError, OSError):
                continue
            if self._paused(time.monotonic()):
                self.dropped += 1
                continue
            with contextlib.suppress(OSError):
                self.tx.sendto(data, ("127.0.0.1", self.out_port))
                self.forwarded += 1

    def pause(self, duration_s: float = math.inf) -> None:
        with self.lock:
            self._until = time.monotonic() + duration_s

    def resume(self) -> None:
        with self.lock:
            self._until = None

    @property
    def paused(self) -> bool:
        return self._paused(time.monotonic())

    def close(self) -> None:
        self.stop.set()
        self.thread.join(2.0)
        self.rx.close()
        self.tx.close()


class Station:
    """The test's side of the runtime: the newest snapshot, every event, the answers."""

    def __init__(self, client: RuntimeProcess) -> None:
        self.client = client
        self.snapshot: Snapshot | None = None
        self.events: list[EventRecord] = []
        self.answers: list[RequestResult] = []

    def pump(self) -> None:
        for m in self.client.poll():
            if isinstance(m, Snapshot):
                self.snapshot = m
            elif isinstance(m, EventRecord):
                self.events.append(m)
            elif isinstance(m, RequestResult):
                self.answers.append(m)

    def view(self, name: str = "quad1") -> VehicleView | None:
        s = self.snapshot
        return None if s is None else next((v for v in s.vehicles if v.name == name), None)

    def wait(self, what: str, cond: Callable[[VehicleView], bool], timeout_s: float) -> VehicleView:
        """Until `cond` holds for the newest view of quad1, or fail after `timeout_s`."""
        deadline = time.monotonic() + timeout_s
        while True:
            self.pump()
            v = self.view()
            if v is not None and cond(v):
                return v
            if time.monotonic() > deadline:
                pytest.fail(f"timed out after {timeout_s} s waiting for {what}; {self.story(v)}")
            time.sleep(POLL_S)

    def request(self, req: UiRequest, timeout_s: float = 5.0) -> RequestResult:
        n = len(self.answers)
        self.client.send(req)
        deadline = time.monotonic() + timeout_s
        while True:
            self.pump()
            for a in self.answers[n:]:
                if a.request == req:
                    return a
            if time.monotonic() > deadline:
                pytest.fail(f"no answer to {req} in {timeout_s} s")
            time.sleep(POLL_S)

    def event(self, what: str, pred: Callable[[str], bool], since: int, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while True:
            self.pump()
            for e in self.events[since:]:
                if pred(e.message):
                    return e.message
            if time.monotonic() > deadline:
                pytest.fail(f"no event {what} in {timeout_s} s; {self.story(self.view())}")
            time.sleep(POLL_S)

    def story(self, v: VehicleView | None) -> str:
        state = (
            "no view"
            if v is None
            else f"mode {v.station_mode}, failsafe {v.failsafe}, armed {v.armed}, "
            f"position {v.position}, set point {v.position_sp}, sent {v.setpoints_sent}, "
            f"mocap age {v.mocap_age_s}"
        )
        tail = "\n".join(f"  {e.t:8.2f} [{e.level}] {e.message}" for e in self.events[-15:])
        return f"{state}\nevents:\n{tail}"


MOCAP_TIMEOUT_S = 0.6  # the runtime's land-after for this test [s]


@pytest.mark.timeout(240)
def test_mocap_dropout_holds_then_lands_and_the_landing_resumes(tmp_path: Path) -> None:
    relay = MocapRelay()
    emu = Emulator(
        EmulatorOptions(
            vehicles=1, calibration_s=1.0, mocap_port=relay.in_port, log=tmp_path / "emu.mcap"
        )
    )
    log = tmp_path / "gs.mcap"
    client: RuntimeProcess | None = None
    try:
        emu.start()
        settings = RuntimeSettings(mocap_timeout_s=MOCAP_TIMEOUT_S)  # land after 0.6 s unseen
        opts = replace(emu.runtime_options(log), mocap_url=relay.url, settings=settings)
        client = RuntimeProcess(opts)
        lines: list[str] = []
        res = run_script(parse_script(HOVER, "hover"), client, None, out=lines.append)
        assert res.ok, "\n".join(lines)
        st = Station(client)
        v = st.wait("a fresh view in hover", lambda v: v.station_mode == "goto", 5.0)
        # the feed through the relay, as the TUI shows it: ~100 frames/s
        v = st.wait(
            "the mocap rate", lambda v: v.mocap_rate_hz is not None and v.mocap_rate_hz > 60, 5.0
        )
        assert v.mocap_rate_hz is not None and v.mocap_rate_hz < 130

        # -- 1. on the way to a target, 0.4 s unseen: hold; back: stays holding --------------
        assert st.request(SetTarget("quad1", TARGET)).ok
        st.wait("under way", lambda v: v.position is not None and v.position[0] > 0.15, 10.0)
        n_ev = len(st.events)
        relay.pause(0.4)
        msg = st.event("'holding'", lambda m: "holding" in m, n_ev, 5.0)
        assert "motion capture lost" in msg
        st.wait("the relay to resume by itself", lambda v: not relay.paused, 2.0)
        v = st.wait("station hold", lambda v: v.station_mode == "hold", 2.0)
        hold_sp = v.position_sp
        assert math.dist(hold_sp, TARGET) > 0.5, hold_sp  # held where it was, not at the target
        # the feed is back (fresh frames) and the station still holds, set points going out
        st.wait("fresh mocap", lambda v: v.mocap_age_s is not None and v.mocap_age_s < 0.1, 3.0)
        assert not any("landing" in e.message for e in st.events[n_ev:]), st.story(st.view())
        # it overshoots the hold point (it was under way), turns back and settles there, the
        # station holding and its set point unchanged all along: it never flies on to TARGET
        max_x = -math.inf
        settled_since: float | None = None
        deadline = time.monotonic() + 15.0
        while True:
            st.pump()
            v = st.view()
            assert v is not None
            assert v.station_mode == "hold" and v.setpoints_sent, st.story(v)
            assert math.dist(v.position_sp, hold_sp) < 1e-6, st.story(v)
            if v.position is not None:
                max_x = max(max_x, v.position[0])
            near = v.position is not None and math.dist(v.position, hold_sp) < 0.15
            if not near:
                settled_since = None
            elif settled_since is None:
                settled_since = time.monotonic()
            elif time.monotonic() - settled_since >= 0.5:
                break
            if time.monotonic() > deadline:
                pytest.fail(f"not settled at the hold point {hold_sp}; {st.story(v)}")
            time.sleep(POLL_S)
        assert max_x < TARGET[0] - 0.4, max_x

        # -- 2. 1.2 s unseen: land, set points stop, the vehicle's failsafe; back: landing ---
        n_ev = len(st.events)
        t_pause = time.monotonic()
        relay.pause()  # resumed by the test below, after at least 1.2 s
        st.event("'landing; set points stopped'", lambda m: "set points stopped" in m, n_ev, 3.0)
        v = st.wait(
            "land, nothing sent", lambda v: v.station_mode == "land" and not v.setpoints_sent, 2.0
        )
        # the vehicle's own link-loss failsafe, 0.5 s after the last set point, in telemetry
        st.wait("failsafe LEVEL_DESCEND", lambda v: v.failsafe == "LEVEL_DESCEND", 2.0)
        while time.monotonic() - t_pause < 1.2:  # the rest of the 1.2 s pause
            time.sleep(POLL_S)
        relay.resume()
        pause_s = time.monotonic() - t_pause
        # well before the vehicle's motors-off stage (2 s after the last set point, at 0.6 s)
        assert pause_s < 2.4, pause_s
        st.event("'set points resumed'", lambda m: "set points resumed" in m, n_ev, 3.0)
        v = st.wait("failsafe cleared", lambda v: v.failsafe == "NONE" and v.setpoints_sent, 3.0)
        assert v.station_mode == "land", st.story(v)  # the landing goes on, from mocap
        st.wait(
            "on the ground, disarmed, station idle",
            lambda v: (
                v.armed is False
                and v.station_mode == "idle"
                and v.position is not None
                and v.position[2] < 0.1
            ),
            30.0,
        )
        summ = client.stop()
        assert summ is not None and summ.error is None
    finally:
        if client is not None:
            client.stop()
        emu.close()
        relay.close()
    assert relay.dropped > 100  # 1.25 s and more of the emulator's 100 Hz feed

    # -- the logs: the station's telemetry records and the emulator's truth ---------------
    stages = [
        str(m.data["failsafe_stage"]).upper() for m in read_messages(log, ["/quad1/autopilot"])
    ]
    assert "LEVEL_DESCEND" in stages and "MOTORS_OFF" not in stages
    modes = [m.data["mode"] for m in read_messages(log, ["/quad1/station"])]
    assert "hold" in modes and "land" in modes
    # the first dropout held (never land before the first hold)
    assert modes.index("hold") < modes.index("land")
    truth = read_messages(tmp_path / "emu.mcap", ["/quad1/truth/state"])
    z = [m.data["position"]["z"] for m in truth]
    assert max(z) > 0.8 and z[-1] < 0.05
