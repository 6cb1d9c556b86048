"""Operator requests, pure: validation, mode changes and acknowledged commands.

`OperatorRequests` is one of the pieces `StationCore` (`groundstation.runtime.core`) is built
from: `handle(t, req)` answers every `UiRequest` with one `RequestResult`, now or when the
vehicle acknowledges the command it caused (`resolve`, which the downlink calls on an
acknowledgement and the core when a command is lost). Time is an argument; nothing here does
I/O. Safety policy is in `groundstation.runtime.core`'s module docstring.
"""

from __future__ import annotations

from dataclasses import replace

from groundstation.bus import (
    RequestResult,
    SetGains,
    SetTarget,
    Shutdown,
    StartScenario,
    UiRequest,
    VehicleAction,
)
from groundstation.control.errors import ControlError
from groundstation.control.pd import PDGains
from groundstation.mcaplog.topics import OPERATOR_TOPIC
from groundstation.protocol.messages import Command, CommandKind
from groundstation.runtime.journal import Journal
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.vehicle import (
    Pending,
    PendingRequest,
    VehicleState,
    request_payload,
)
from groundstation.scenarios.catalogue import LIVE_SCENARIOS
from groundstation.scenarios.errors import ScenarioError
from groundstation.scenarios.pair import PairConfig
from groundstation.scenarios.runner import ScenarioRun
from groundstation.station.errors import StationError, ValidationError
from groundstation.station.fleet import Fleet
from groundstation.station.types import StationMode
from groundstation.station.validation import validate_target
from groundstation.station.vehicle import VehicleStation

ACTIONS = ("arm", "disarm", "hold", "land", "kill", "idle", "calibrate")


def is_urgent(req: UiRequest) -> bool:
    """A request the loop handles the moment it arrives, even in the guard before a tick: the
    emergency kill (of one vehicle or of all). Everything else waits for the tick."""
    return isinstance(req, VehicleAction) and req.action == "kill"


class OperatorRequests:
    """The operator's requests and the commands they cause.

    Owns the requests waiting for acknowledgements (`PendingRequest` by id), the live scenario
    run the operator started (`scenario`) and whether the station is shutting down. Is handed,
    and shares with the rest of `StationCore`: the vehicles' state (`vehicles`, by name; each
    `VehicleState` keeps its own queued bytes and pending commands), the fleet, the settings,
    the coupling pair (if any) and the journal that events, answers and log records go to.
    """

    def __init__(
        self,
        vehicles: dict[str, VehicleState],
        fleet: Fleet,
        settings: RuntimeSettings,
        journal: Journal,
        pair: PairConfig | None = None,
    ) -> None:
        self.v = vehicles
        self.fleet = fleet
        self.settings = settings
        self.journal = journal
        self.pair = pair
        self.scenario: ScenarioRun | None = None
        self.shutting_down = False
        self._requests: dict[int, PendingRequest] = {}
        self._next_request = 1

    def station(self, name: str) -> VehicleStation:
        return self.fleet.stations[name]

    def _answer(self, t: float, req: UiRequest, ok: bool, message: str) -> None:
        self.journal.result(RequestResult(req, ok, message))
        self.journal.record(
            OPERATOR_TOPIC,
            t,
            {
                "t": t,
                "kind": type(req).__name__,
                "request": request_payload(req),
                "phase": "result",
                "ok": ok,
                "message": message,
            },
        )
        if not ok:
            self.journal.event(t, "warning", f"refused: {message}")

    def _targets(self, vehicle: str) -> list[str]:
        if vehicle == "*":
            return list(self.v)
        if vehicle not in self.v:
            raise ValidationError(f"no vehicle {vehicle!r}; vehicles: {', '.join(self.v)}")
        return [vehicle]

    # ----------------------------------------------------------------- requests
    def handle(self, t: float, req: UiRequest) -> None:
        """Act on an operator request; its `RequestResult` is queued now or when acked."""
        self.journal.record(
            OPERATOR_TOPIC,
            t,
            {
                "t": t,
                "kind": type(req).__name__,
                "request": request_payload(req),
                "phase": "request",
            },
        )
        try:
            if isinstance(req, SetTarget):
                self._set_target(t, req)
            elif isinstance(req, VehicleAction):
                self._action(t, req)
            elif isinstance(req, SetGains):
                self._set_gains(t, req)
            elif isinstance(req, StartScenario):
                self._start_scenario(t, req)
            elif isinstance(req, Shutdown):
                self.shutdown(t)
                self._answer(t, req, True, "shutting down")
            else:
                self._answer(t, req, False, f"unknown request {type(req).__name__}")
        except (ValidationError, StationError, ControlError, ScenarioError) as e:
            self._answer(t, req, False, str(e))

    def _start_scenario(self, t: float, req: StartScenario) -> None:
        sc = LIVE_SCENARIOS.get(req.name)
        if sc is None:
            raise ValidationError(
                f"no scenario {req.name!r}; live scenarios: {', '.join(LIVE_SCENARIOS)}"
            )
        if self.pair is None:
            raise ValidationError(
                f"{sc.name} needs a coupling pair: start the station with --pair UPPER:LOWER "
                "(vehicles that carry the coupling assembly)"
            )
        if self.scenario is not None and self.scenario.active:
            raise ValidationError(f"scenario {self.scenario.scenario.name} is still running")
        p = self.pair
        for n in (p.upper, p.lower):
            v = self.v[n]
            age = v.mocap_age(t)
            if age is None or age > self.settings.mocap_timeout_s:
                raise ValidationError(f"{sc.name}: no motion capture of {n}")
            if v.protocol == "v2" and not v.armed:
                raise ValidationError(f"{sc.name}: {n} is not armed")
            if not v.connected():
                raise ValidationError(f"{sc.name}: {n}'s link is {v.link_state}")
        run = ScenarioRun(sc, p, self.fleet, t, self.settings.geofence)  # ScenarioError: why not
        self.fleet.plans.pop(p.upper, None)  # a finished run's plan; its detector restarts
        self.fleet.coupled_at.pop(p.upper, None)
        self.scenario = run
        for m in run.begin():
            self.journal.event(t, "info", m)
        self._answer(t, req, True, f"{sc.name} started: {p.upper} above {p.lower}")

    def _set_target(self, t: float, req: SetTarget) -> None:
        (name,) = self._targets(req.vehicle) if req.vehicle != "*" else [""]
        if not name:
            raise ValidationError("a set point is for one vehicle, not '*'")
        pos, yaw = validate_target(req.position, req.yaw, self.settings.geofence)
        v = self.v[name]
        msg = f"{name}: set point ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f}) m refused: "
        if v.protocol == "v2":
            if v.telemetry is None:
                raise ValidationError(msg + "no telemetry from the vehicle yet")
            if not v.armed:
                raise ValidationError(msg + "not armed; arm it first (a set point flies it)")
        age = v.mocap_age(t)
        if age is None or age > self.settings.mocap_timeout_s:
            raise ValidationError(msg + "no motion capture of it (a set point needs its position)")
        self.fleet.goto(t, name, pos, yaw)
        self._answer(t, req, True, f"{name} flying to ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f}) m")

    def _set_gains(self, t: float, req: SetGains) -> None:
        names = self._targets(req.vehicle)
        gains = PDGains(kp=req.kp, kd=req.kd)  # ControlError names a bad gain
        for n in names:
            st = self.station(n)
            if st.scheduler is not None:  # a schedule runs: retune the stage in force
                self.journal.event(t, "info", f"{st.scheduler.retune(gains)} for {n}", n)
                continue
            st.hl_params = replace(st.hl_params, gains=gains)
            st.controller.params = st.hl_params
        self.journal.event(t, "info", f"gains of {', '.join(names)}: kp {gains.kp}, kd {gains.kd}")
        self._answer(t, req, True, f"gains set for {', '.join(names)}")

    def _action(self, t: float, req: VehicleAction) -> None:
        if req.action not in ACTIONS:
            raise ValidationError(f"unknown action {req.action!r}; one of {', '.join(ACTIONS)}")
        names = self._targets(req.vehicle)
        rid = self._next_request
        self._next_request += 1
        pend = PendingRequest(req, set())
        self._requests[rid] = pend
        for n in names:
            try:
                note = self._action_one(t, n, req.action, rid)
            except (ValidationError, StationError) as e:
                pend.failures.append(str(e))
            else:
                if note:
                    pend.notes.append(note)
        self._maybe_finish(t, rid)

    def _action_one(self, t: float, name: str, action: str, rid: int) -> str | None:
        """Do `action` on one vehicle; a note if done now, None if waiting for an ack."""
        v, st = self.v[name], self.station(name)
        h = v.height()
        flying = h is not None and h > self.settings.airborne_m and st.mode is not StationMode.IDLE
        if action == "kill":
            st.idle()
            self.journal.event(t, "error", f"KILL {name}", name)
            return self.command(t, v, CommandKind.KILL, rid, "KILL")
        if action == "land":
            self.fleet.land(name)
            return f"{name} landing"
        if action == "hold":
            age = v.mocap_age(t)
            if age is None or age > self.settings.mocap_timeout_s:
                raise ValidationError(f"{name}: hold needs motion capture of it")
            st.hold()
            return f"{name} holding"
        if action in ("idle", "disarm") and flying:
            raise ValidationError(
                f"{name} is flying (z = {h:.2f} m): {action} would drop it; land first, or kill"
            )
        if action == "idle":
            st.idle()
            return f"{name} idle"
        if action == "disarm":
            st.idle()
            return self.command(t, v, CommandKind.DISARM, rid, "disarm")
        # arm, calibrate: from idle only
        if st.mode is not StationMode.IDLE:
            raise ValidationError(f"{name} is in {st.mode.value}: {action} from idle only")
        kind = CommandKind.ARM if action == "arm" else CommandKind.CALIBRATE
        return self.command(t, v, kind, rid, action)

    def command(
        self, t: float, v: VehicleState, kind: CommandKind, rid: int | None, what: str
    ) -> str | None:
        """Queue command `kind` for `v` (acknowledged, retried by `StationCore.service`), part of
        request `rid` if not None; a note instead if v1 cannot carry it (kill only). Raises
        `ValidationError` if it cannot be sent."""
        if v.protocol != "v2" or v.encoder is None:
            if kind is CommandKind.KILL:
                return (
                    f"{v.name}: v1 carries no commands; set points now at idle thrust "
                    "(the vehicle's own switch or failsafe stops the motors)"
                )
            raise ValidationError(f"{v.name}: v1 carries no commands; {what} needs protocol v2")
        if not v.connected():
            extra = (
                "; its failsafe stops the motors 2 s after the last set point"
                if kind is CommandKind.KILL
                else ""
            )
            raise ValidationError(f"{v.name}: link {v.link_state}, {what} not sent{extra}")
        v.cmd_seq = (v.cmd_seq + 1) & 0xFF
        cmd = Command(kind, v.cmd_seq)
        v.out += v.encoder.encode(cmd)
        v.tx_frames.add(t)
        v.pending[cmd.seq] = Pending(cmd, t, 1, rid)
        if rid is not None:
            self._requests[rid].parts.add(v.name)
        return None

    def _maybe_finish(self, t: float, rid: int) -> None:
        pend = self._requests.get(rid)
        if pend is None or pend.parts:
            return
        del self._requests[rid]
        ok = not pend.failures
        self._answer(t, pend.request, ok, "; ".join(pend.failures + pend.notes))

    def resolve(self, t: float, v: VehicleState, p: Pending, ok: bool, msg: str) -> None:
        """A pending command of `v` is done (acknowledged, refused or given up): its request is
        answered once all its vehicles are; a failed command of no request is an event."""
        if p.request_id is None:
            if not ok:
                self.journal.event(t, "warning", msg, v.name)
            return
        pend = self._requests.get(p.request_id)
        if pend is None:
            return
        pend.parts.discard(v.name)
        (pend.notes if ok else pend.failures).append(msg)
        self._maybe_finish(t, p.request_id)

    def shutdown(self, t: float) -> None:
        """Quitting: every station idle, every armed vehicle disarmed (v2)."""
        self.shutting_down = True
        for v in self.v.values():
            self.station(v.name).idle()
            if v.protocol == "v2" and v.connected() and v.armed:
                self.command(t, v, CommandKind.DISARM, None, "disarm")
        self.journal.event(t, "info", "shutdown: stations idle, armed vehicles disarmed")

    def commands_pending(self) -> bool:
        """Whether any vehicle has a command not yet acknowledged or given up."""
        return any(v.pending for v in self.v.values())
