"""Flight scripts for `groundstation --headless SCRIPT`: the file format, its parser, and a
pure runner that turns snapshots into operator requests (`flightscript_runner.py`).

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

from groundstation.bus import Snapshot, VehicleView
from groundstation.headless.errors import ScriptError

ACTIONS = ("arm", "disarm", "hold", "land", "kill", "idle", "calibrate")
CONDITIONS = ("ready", "armed", "disarmed", "reached", "landed", "motors-off", "link",
              "failsafe", "mode", "near")  # fmt: skip
DEFAULT_TIMEOUT_S = 30.0
DEFAULT_TOL_M = 0.15
MOTORS_OFF_US = 1000.5  # a pulse at or below this is "off" (the ESC's no-throttle pulse)
LANDED_M = 0.1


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
        if not args:
            raise ScriptError(
                f"line {i}: options without a step ({body!r}); a line starts with its step"
            )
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


def load_script(path: str) -> FlightScript:
    with open(path, "rb") as f:
        data = f.read()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScriptError(
            f"{path}: not UTF-8 text (byte {e.start} is 0x{data[e.start]:02X}); "
            "a flight script is a text file of steps, one per line"
        ) from None
    return parse_script(text, name=path)
