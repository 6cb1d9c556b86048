"""The MAVLink bridge's decisions, pure: decoded MAVLink messages (with their source address
and the signing clock) and the runtime's state in; the runtime's own requests and MAVLink
messages to send out. Time is an argument everywhere.

    on_message(t, msg, source, stamp) ─► UiRequests (VehicleAction, SetTarget) for
                          `StationCore.handle`, or a COMMAND_ACK at once (unsupported, the
                          kill latch); nothing when signing refuses it
    on_snapshot(t, snap)  the newest state: what HEARTBEAT … LOCAL_POSITION_NED report
    on_result(t, result)  the runtime's answer to one of our requests ─► COMMAND_ACK (+ the
                          refusal's reason as STATUSTEXT); False if it was not ours
    on_event(t, event)    a runtime event ─► STATUSTEXT from the vehicle it names
    on_operator(t, req)   what the operator (the UI) asked: a KILL latches (commands.py)
    poll(t)               every (system id, message) due now: answers, texts, the streams
    take_notes(t)         the audit's lines for the operator's event log (MCAP)

`MavlinkBridge` owns its parts, each a concept of its own: the signing policy
(`signing.SigningPolicy`, when the settings hold a key: every message must be signed with it,
replays refused), the command translation (`commands.CommandTranslator`), the periodic
streams (`streams.TelemetryStreams`), the replies queue (`replies.Replies`) and the audit of
what clients asked (`audit.CommandAudit`: every command with its source address, accepted or
refused and why, flood-limited). Each vehicle is one MAVLink system (system ids 1, 2, … in
vehicle order; component MAV_COMP_ID_AUTOPILOT1). A SETUP_SIGNING from a client (MAVProxy's
`signing setup` sends its key in clear) is refused and its contents never logged: the key is
the key file's.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

from pymavlink.dialects.v20 import common as mav

from groundstation.bus import EventRecord, RequestResult, Snapshot, UiRequest, VehicleView
from groundstation.mavlink.audit import CommandAudit
from groundstation.mavlink.commands import CommandTranslator, command_name
from groundstation.mavlink.replies import Outgoing, Replies
from groundstation.mavlink.settings import BridgeSettings
from groundstation.mavlink.signing import SigningPolicy
from groundstation.mavlink.streams import TelemetryStreams, heartbeat

SEVERITY = {"info": mav.MAV_SEVERITY_INFO, "warning": mav.MAV_SEVERITY_WARNING,
            "error": mav.MAV_SEVERITY_ERROR}  # fmt: skip
# what a client may send that asks something of a vehicle: a line each when refused (others
# refused are counted in the audit's summaries), a line when not supported
COMMANDS = frozenset({
    "COMMAND_LONG", "COMMAND_INT", "SET_POSITION_TARGET_LOCAL_NED",
    "SET_POSITION_TARGET_GLOBAL_INT", "SET_ATTITUDE_TARGET", "SET_MODE", "MANUAL_CONTROL",
    "RC_CHANNELS_OVERRIDE", "SETUP_SIGNING", "MISSION_COUNT", "MISSION_ITEM_INT",
    "PARAM_SET", "SET_HOME_POSITION",
})  # fmt: skip


class MavlinkBridge:
    """The bridge for a set of vehicles (see the module docstring)."""

    def __init__(self, vehicles: Sequence[str], settings: BridgeSettings | None = None) -> None:
        self.settings = s = settings or BridgeSettings()
        self.sysids: dict[str, int] = {n: i + 1 for i, n in enumerate(vehicles)}
        self.names: dict[int, str] = {i: n for n, i in self.sysids.items()}
        self.snapshot: Snapshot | None = None
        self.clients: dict[tuple[int, int], float] = {}  # GCS (sys, comp) → last heard [s]
        self.replies = Replies()
        self.audit = CommandAudit()
        self.signing: SigningPolicy | None = None
        if s.signing_key is not None:
            self.signing = SigningPolicy(
                s.signing_key, allow_unsigned=s.allow_unsigned, window_s=s.replay_window_s
            )
        self.commands = CommandTranslator(self.sysids, self.view, self.replies, self.audit)
        self.streams = TelemetryStreams(self.sysids, s)
        self._last_t = 0.0
        self.accepted = False  # whether the last message passed the signing policy
        self._name_re = re.compile(
            r"\b("
            + "|".join(re.escape(n) for n in sorted(vehicles, key=len, reverse=True))
            + r")\b"
        )
        for w in s.warnings:
            self.audit.note(w)
        if self.signing is not None:
            unsigned = "accepted too" if s.allow_unsigned else "refused"
            self.audit.note(f"signing required (key {self.signing.fingerprint}); "
                            f"unsigned messages {unsigned}")  # fmt: skip

    @property
    def killed(self) -> set[str]:
        return self.commands.killed

    # ----------------------------------------------------------------- inputs
    def view(self, name: str) -> VehicleView | None:
        if self.snapshot is None:
            return None
        return next((v for v in self.snapshot.vehicles if v.name == name), None)

    def on_snapshot(self, t: float, snap: Snapshot) -> None:
        """The runtime's newest state."""
        self.snapshot = snap

    def on_operator(self, t: float, req: UiRequest) -> None:
        """A request from the operator's UI (not ours): the kill latch (commands.py)."""
        self.commands.on_operator(req)

    def on_message(
        self, t: float, msg: Any, source: str = "local", stamp: int = 0
    ) -> list[UiRequest]:
        """A decoded MAVLink message from a client at `source` ("udp HOST:PORT"), `stamp` the
        signing clock now (`signing.signing_stamp`); the requests to hand to the runtime
        (`StationCore.handle`), in order. Answers that need no runtime are queued at once."""
        self._last_t = t
        kind = msg.get_type()
        src = (int(msg.get_srcSystem()), int(msg.get_srcComponent()))
        self.accepted = True
        if self.signing is not None:
            verdict = self.signing.check(bytes(msg.get_msgbuf()), stamp)
            self.accepted = verdict.ok
            if not verdict.ok:
                if kind not in COMMANDS:  # a HEARTBEAT, a parameter request …: counted
                    self.audit.count(t, source, f"{kind} refused {verdict.reason}")
                    return []
                what = command_name(int(msg.command)) if kind == "COMMAND_LONG" else kind
                n = self.signing.counts[verdict.reason]
                self.audit.line(t, source, f"{what} (client {src[0]}:{src[1]}) refused: "
                                f"{verdict.reason} (signing required; {n} so far)",
                                f"refused {verdict.reason}")  # fmt: skip
                return []
        if kind == "HEARTBEAT":
            if src not in self.clients or t - self.clients[src] > self.settings.gcs_timeout_s:
                self.audit.note(f"client {src[0]}:{src[1]} connected from {source}")
            self.clients[src] = t
            return []
        if kind == "COMMAND_LONG":
            return self.commands.command_long(t, msg, src, source)
        if kind == "SET_POSITION_TARGET_LOCAL_NED":
            return self.commands.position_target(t, msg, src, source)
        if kind == "SETUP_SIGNING":  # never log its fields: they are a key
            self.audit.line(t, source, f"SETUP_SIGNING (client {src[0]}:{src[1]}) refused: the "
                            "signing key is the key file's, never set over MAVLink",
                            "refused setup_signing")  # fmt: skip
            return []
        if kind == "COMMAND_INT" and int(msg.target_system) in self.names:
            self.replies.ack(int(msg.target_system), int(msg.command),
                             mav.MAV_RESULT_UNSUPPORTED, src)  # fmt: skip
        if kind in COMMANDS:
            self.audit.line(t, source, f"{kind} (client {src[0]}:{src[1]}) ignored: not "
                            "supported", "ignored")  # fmt: skip
        return []

    def owns(self, result: RequestResult) -> bool:
        """Whether `result` answers one of our requests (by identity: the UI's are others)."""
        return self.commands.owns(result)

    def on_result(self, t: float, result: RequestResult) -> bool:
        """The runtime's answer to a request; True (and answered over MAVLink) if it was ours."""
        self._last_t = t
        return self.commands.on_result(t, result)

    def on_event(self, t: float, ev: EventRecord) -> None:
        """A runtime event → STATUSTEXT from the vehicle it names (the first one), else from
        system 1. Refusals are left out (a client hears the refusals of its own requests), and so
        are the bridge's own notes."""
        if ev.message.startswith(("refused: ", "mavlink: ")):  # its own notes stay home
            return
        m = self._name_re.search(ev.message)
        sysid = self.sysids[m.group(1)] if m else 1
        self.replies.text(sysid, SEVERITY.get(ev.level, mav.MAV_SEVERITY_INFO), ev.message)

    # ----------------------------------------------------------------- outputs
    def take_notes(self, t: float | None = None) -> list[str]:
        """What clients asked and what became of it, for the operator's event log (cleared)."""
        return self.audit.take(self._last_t if t is None else t)

    def poll(self, t: float) -> list[Outgoing]:
        """Every message due at `t` (cleared): answers and texts queued since the last call,
        then the periodic streams."""
        self._last_t = t
        out = self.replies.take()
        for c, last in list(self.clients.items()):
            if t - last > self.settings.gcs_timeout_s:
                del self.clients[c]
                self.audit.note(f"client {c[0]}:{c[1]} silent, gone")
        return out + self.streams.poll(t, self.view)

    def heartbeat(self, name: str) -> Any:
        """`name`'s HEARTBEAT from the newest snapshot (streams.py)."""
        return heartbeat(self.view(name))

    def sys_status(self, t: float, name: str) -> Any:
        """`name`'s SYS_STATUS (streams.py)."""
        return self.streams.sys_status(t, name, self.view(name))
