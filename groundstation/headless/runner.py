"""The flight-script runner, pure: snapshots in, operator requests and emulator actions out.

`ScriptRunner` walks a parsed `FlightScript` (format and parser in flightscript.py) step by
step, the same requests the TUI sends; `groundstation.headless.run` is the shell that feeds it the
runtime's snapshots and answers and carries out what it asks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from groundstation.bus import (
    RequestResult,
    SetGains,
    SetTarget,
    Snapshot,
    StartScenario,
    UiRequest,
    VehicleAction,
)
from groundstation.headless.errors import ScriptError
from groundstation.headless.script import ACTIONS, FlightScript, Step, holds


@dataclass(frozen=True)
class EmulatorAction:
    what: str  # "kill" | "restart"


@dataclass(frozen=True)
class StepResult:
    step: Step
    ok: bool
    message: str
    t_start: float
    t_end: float


Action = UiRequest | EmulatorAction


def request_for(step: Step) -> UiRequest:
    a = step.args
    if step.verb in ACTIONS:
        return VehicleAction(a[0], step.verb)
    if step.verb == "goto":
        x, y, z = (float(v) for v in a[1:4])
        return SetTarget(a[0], (x, y, z), math.radians(float(step.opts.get("yaw", 0.0))))
    if step.verb == "gains":
        kp = tuple(float(v) for v in step.opts["kp"].split(","))
        kd = tuple(float(v) for v in step.opts["kd"].split(","))
        return SetGains(a[0], (kp[0], kp[1], kp[2]), (kd[0], kd[1], kd[2]))
    if step.verb == "scenario":
        return StartScenario(a[0])
    raise ScriptError(f"line {step.line}: {step.verb} is not a request")


class ScriptRunner:
    """Runs a `FlightScript` against snapshots and answers; returns the actions to take.

    Pure: the caller passes the time (any monotonic clock [s]) and what arrived since the last
    call; `update` returns requests for the runtime and emulator actions for the driver.
    """

    def __init__(self, script: FlightScript) -> None:
        self.script = script
        self.i = 0
        self.results: list[StepResult] = []
        self.failed = False
        self._t0: float | None = None  # current step's start
        self._sent: UiRequest | None = None
        self._held_since: float | None = None
        self._emu_wait = False

    @property
    def done(self) -> bool:
        return self.failed or self.i >= len(self.script.steps)

    @property
    def step(self) -> Step | None:
        return None if self.done else self.script.steps[self.i]

    def skipped(self) -> list[Step]:
        return list(self.script.steps[self.i + 1 :]) if self.failed else []

    def _finish(self, t: float, ok: bool, msg: str) -> None:
        st = self.script.steps[self.i]
        self.results.append(StepResult(st, ok, msg, self._t0 or t, t))
        self._t0, self._sent, self._held_since, self._emu_wait = None, None, None, False
        if ok:
            self.i += 1
        else:
            self.failed = True

    def emulator_done(self, t: float, ok: bool, message: str) -> None:
        if self._emu_wait:
            self._finish(t, ok, message)

    def update(
        self, t: float, snap: Snapshot | None, answers: Sequence[RequestResult] = ()
    ) -> list[Action]:
        out: list[Action] = []
        while not self.done:
            st = self.script.steps[self.i]
            if self._t0 is None:
                self._t0 = t
            before = self.i
            act = self._advance(t, st, snap, answers)
            if act is not None:
                out.append(act)
            if self.i == before or self.failed:
                break
        return out

    def _advance(
        self, t: float, st: Step, snap: Snapshot | None, answers: Sequence[RequestResult]
    ) -> Action | None:
        assert self._t0 is not None
        elapsed = t - self._t0
        if st.verb == "sleep":
            if elapsed >= float(st.args[0]):
                self._finish(t, True, "")
            return None
        if st.verb == "emulator":
            if not self._emu_wait:
                self._emu_wait = True
                return EmulatorAction(st.args[0])
            return None
        if st.verb in ("wait", "check"):
            ok = snap is not None and holds(snap, st)
            if st.verb == "check":
                if snap is None:
                    return None
                self._finish(t, ok, "" if ok else self._why(snap, st))
                return None
            hold_s = float(st.opts.get("for", 0.0))
            if ok:
                if self._held_since is None:
                    self._held_since = t
                if t - self._held_since >= hold_s:
                    self._finish(t, True, f"after {elapsed:.2f} s")
                    return None
            else:
                self._held_since = None
            if elapsed > st.timeout_s:
                why = "" if snap is None else ": " + self._why(snap, st)
                self._finish(t, False, f"timed out after {st.timeout_s:g} s{why}")
            return None
        # a request
        if self._sent is None:
            self._sent = request_for(st)
            return self._sent
        for a in answers:
            if a.request == self._sent:
                want_ok = st.opts.get("expect", "ok") == "ok"
                if a.ok == want_ok:
                    self._finish(t, True, a.message)
                else:
                    verdict = "accepted" if a.ok else "refused"
                    self._finish(t, False, f"{verdict}, expected otherwise: {a.message}")
                return None
        if elapsed > st.timeout_s:
            self._finish(t, False, f"no answer from the runtime in {st.timeout_s:g} s")
        return None

    @staticmethod
    def _why(snap: Snapshot, st: Step) -> str:
        veh = st.args[1]
        parts = []
        for v in snap.vehicles:
            if veh not in ("*", v.name):
                continue
            pos = (
                "-" if v.position is None else "(" + ", ".join(f"{x:.2f}" for x in v.position) + ")"
            )
            parts.append(
                f"{v.name}: mode {v.station_mode}, link {v.link.state}, vehicle "
                f"{v.vehicle_mode}, armed {v.armed}, failsafe {v.failsafe}, at {pos}"
            )
        return "; ".join(parts) or f"no vehicle {veh!r}"
