"""Flight scripts for `groundstation --headless SCRIPT`: the file format, its parser, and a
pure runner that turns snapshots into operator requests (the same ones the TUI sends).

Format (UTF-8 text, one step per line, run in order; `#` starts a comment)::

    # two vehicles, point to point
    wait ready *                 timeout=60   # linked, calibrated (LED off), seen by mocap
    arm *                                     # the runtime (and the vehicle) must accept it
    goto quad1 1.0 0.0 1.0                    # x y z [m]; yaw=DEG optional (default 0)
    goto quad2 -1.0 1.5 1.0 yaw=90
    goto quad1 0 0 -1            expect=refused   # a check: this one must be refused
    wait reached quad1 tol=0.15 for=1 timeout=20  # |position − set point| <= tol for 1 s
    sleep 2
    land *
    wait landed *                timeout=20
    check near quad1 1.0 0.0 0.0 tol=0.3      # an instant check, no waiting

Vehicles are names (`quad1`) or `*` (every vehicle). Lengths in m, angles in degrees, times in
s. Steps:

- requests: `arm`, `disarm`, `hold`, `land`, `kill`, `idle`, `calibrate` VEH;
  `goto VEH X Y Z [yaw=DEG]`; `gains VEH kp=X,Y,Z kd=X,Y,Z`; `scenario NAME`.
  Each waits for the runtime's answer; `expect=ok` (default) or `expect=refused`.
- `wait COND VEH … [timeout=S] [for=S]` until COND holds (for `for` seconds, default 0);
  COND is `ready`, `armed`, `disarmed`, `reached [tol=M]`, `landed`, `motors-off` (disarmed,
  every pulse <= 1000 µs), `link STATE` (connected | lost | connecting), `failsafe STAGE`
  (NONE | LEVEL_DESCEND | MOTORS_OFF), `mode MODE` (idle | hold | goto | land | …).
  Default timeout 30 s.
- `check COND VEH …` the same condition, now, once; `check near VEH X Y Z [tol=M]`.
- `sleep S`; `emulator kill` / `emulator restart` (with `--emulate`: the fault drills).

A failed step (refused when it should not be, a timed-out wait, a failed check) fails the
script: the remaining steps are skipped and `groundstation --headless` lands what flies
(`--on-fail`), prints the summary and exits with status 1.
"""

from __future__ import annotations

import math
import shlex
from collections.abc import Sequence
from dataclasses import dataclass, field

from groundstation.bus import (
    RequestResult,
    SetGains,
    SetTarget,
    Snapshot,
    StartScenario,
    UiRequest,
    VehicleAction,
    VehicleView,
)

ACTIONS = ("arm", "disarm", "hold", "land", "kill", "idle", "calibrate")
CONDITIONS = ("ready", "armed", "disarmed", "reached", "landed", "motors-off", "link",
              "failsafe", "mode", "near")  # fmt: skip
DEFAULT_TIMEOUT_S = 30.0
DEFAULT_TOL_M = 0.15
MOTORS_OFF_US = 1000.5  # a pulse at or below this is "off" (the ESC's no-throttle pulse)
LANDED_M = 0.1


class ScriptError(ValueError):
    """A script that does not parse; the message gives the line and what is expected."""


@dataclass(frozen=True)
class Step:
    line: int
    text: str  # the source line, for the summary
    verb: str  # request verbs, "wait", "check", "sleep", "emulator"
    args: tuple[str, ...]
    opts: dict[str, str] = field(default_factory=dict)

    @property
    def timeout_s(self) -> float:
        return float(self.opts.get("timeout", DEFAULT_TIMEOUT_S))


@dataclass(frozen=True)
class FlightScript:
    steps: tuple[Step, ...]
    name: str = "script"

    def vehicles(self) -> set[str]:
        """Every vehicle name the script mentions (not '*')."""
        out: set[str] = set()
        for s in self.steps:
            v = _vehicle_arg(s)
            if v is not None and v != "*":
                out.add(v)
        return out

    def uses_emulator(self) -> bool:
        return any(s.verb == "emulator" for s in self.steps)


def _vehicle_arg(s: Step) -> str | None:
    if s.verb in ACTIONS or s.verb in ("goto", "gains"):
        return s.args[0]
    if s.verb in ("wait", "check"):
        return s.args[1] if len(s.args) > 1 else None
    return None


def _floats(words: Sequence[str], n: int, what: str, line: int) -> list[float]:
    try:
        vals = [float(w) for w in words]
    except ValueError:
        raise ScriptError(
            f"line {line}: {what} needs {n} numbers, got {' '.join(words)!r}"
        ) from None
    if len(vals) != n:
        raise ScriptError(f"line {line}: {what} needs {n} numbers, got {len(vals)}")
    return vals


def _check_step(s: Step) -> None:
    a, ln = s.args, s.line
    if s.verb in ACTIONS:
        if len(a) != 1:
            raise ScriptError(f"line {ln}: {s.verb} VEHICLE (a name or *)")
    elif s.verb == "goto":
        if len(a) != 4:
            raise ScriptError(f"line {ln}: goto VEHICLE X Y Z [yaw=DEG]")
        _floats(a[1:], 3, "goto", ln)
    elif s.verb == "gains":
        if len(a) != 1 or "kp" not in s.opts or "kd" not in s.opts:
            raise ScriptError(f"line {ln}: gains VEHICLE kp=X,Y,Z kd=X,Y,Z")
        for k in ("kp", "kd"):
            _floats(s.opts[k].split(","), 3, k, ln)
    elif s.verb == "scenario":
        if len(a) != 1:
            raise ScriptError(f"line {ln}: scenario NAME")
    elif s.verb in ("wait", "check"):
        if not a or a[0] not in CONDITIONS:
            raise ScriptError(f"line {ln}: {s.verb} CONDITION …, CONDITION one of {CONDITIONS}")
        need = {"link": 3, "failsafe": 3, "mode": 3, "near": 5}.get(a[0], 2)
        if len(a) != need:
            raise ScriptError(f"line {ln}: {s.verb} {a[0]} needs {need - 1} arguments")
        if a[0] == "near":
            _floats(a[2:], 3, "near", ln)
        if a[0] == "near" and s.verb == "wait":
            raise ScriptError(f"line {ln}: use 'wait reached' (near is for check)")
    elif s.verb == "sleep":
        _floats(a, 1, "sleep", ln)
    elif s.verb == "emulator":
        if a not in (("kill",), ("restart",)):
            raise ScriptError(f"line {ln}: emulator kill | emulator restart")
    else:
        raise ScriptError(
            f"line {ln}: unknown step {s.verb!r}; steps: {', '.join(ACTIONS)}, goto, gains, "
            "scenario, wait, check, sleep, emulator"
        )
    for k, v in s.opts.items():
        if k in ("timeout", "for", "tol", "yaw"):
            _floats([v], 1, k, ln)
        elif k == "expect" and v not in ("ok", "refused"):
            raise ScriptError(f"line {ln}: expect=ok or expect=refused, got {v!r}")
        elif k not in ("expect", "kp", "kd"):
            raise ScriptError(f"line {ln}: unknown option {k}=")


def parse_script(text: str, name: str = "script") -> FlightScript:
    steps = []
    for i, raw in enumerate(text.splitlines(), start=1):
        body = raw.split("#", 1)[0].strip()
        if not body:
            continue
        try:
            words = shlex.split(body)
        except ValueError as e:
            raise ScriptError(f"line {i}: {e}") from None
        opts = dict(w.split("=", 1) for w in words if "=" in w)
        args = tuple(w for w in words if "=" not in w)
        step = Step(i, body, args[0].lower(), args[1:], opts)
        _check_step(step)
        steps.append(step)
    if not steps:
        raise ScriptError(f"{name}: no steps")
    return FlightScript(tuple(steps), name)


# --------------------------------------------------------------------------- conditions
def _dist(a: Sequence[float], b: Sequence[float]) -> float:
    return math.dist(tuple(a), tuple(b))


def condition(view: VehicleView, cond: str, args: Sequence[str], opts: dict[str, str]) -> bool:
    """Whether `cond` holds for one vehicle's view."""
    tol = float(opts.get("tol", DEFAULT_TOL_M))
    if cond == "ready":
        calibrated = view.vehicle_mode in ("DISARMED", "ARMED") or (
            view.vehicle_mode is None and view.link.protocol == "v1"
        )
        return view.link.state == "connected" and calibrated and view.position is not None
    if cond == "armed":
        return view.armed is True
    if cond == "disarmed":
        return view.armed is False
    if cond == "reached":
        return (
            view.position is not None
            and view.station_mode in ("goto", "hold", "coupled")
            and _dist(view.position, view.position_sp) <= tol
        )
    if cond == "landed":
        return (
            view.station_mode == "idle"
            and view.position is not None
            and view.position[2] < LANDED_M
        )
    if cond == "motors-off":
        return (
            view.armed is False
            and bool(view.pulses_us)
            and max(view.pulses_us or (0,)) <= MOTORS_OFF_US
        )
    if cond == "link":
        return view.link.state == args[0]
    if cond == "failsafe":
        return (view.failsafe or "").upper() == args[0].upper()
    if cond == "mode":
        return view.station_mode == args[0]
    if cond == "near":
        p = [float(x) for x in args[:3]]
        return view.position is not None and _dist(view.position, p) <= tol
    raise ScriptError(f"unknown condition {cond!r}")


def holds(snap: Snapshot, step: Step) -> bool:
    cond, veh, rest = step.args[0], step.args[1], step.args[2:]
    views = [v for v in snap.vehicles if veh in ("*", v.name)]
    return bool(views) and all(condition(v, cond, rest, step.opts) for v in views)


# --------------------------------------------------------------------------- the runner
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


def load_script(path: str) -> FlightScript:
    with open(path, encoding="utf-8") as f:
        return parse_script(f.read(), name=path)
