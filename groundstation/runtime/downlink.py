"""What comes down the link, pure: bytes → frames → telemetry, acknowledgements, heartbeats.

`Downlink` is one of the pieces `StationCore` (`groundstation.runtime.core`) is built from,
beside its operator requests (`groundstation.runtime.requests`): `on_rx(t, vehicle, bytes)`
decodes, logs and acts. Telemetry keeps the vehicle's state (armed, failsafe, calibration) and
the set point → actuation latency from the sequence numbers it echoes; a vehicle that reports
itself disarmed idles its station; an acknowledgement resolves the operator request that caused
the command. Time is an argument; nothing here does I/O.
"""

from __future__ import annotations

from collections.abc import Callable

from groundstation.protocol.messages import (
    ACK_REASON_TEXT,
    AckReason,
    CommandAck,
    CommandKind,
    Heartbeat,
    ResetCause,
    Telemetry,
    VehicleMode,
)
from groundstation.runtime.journal import Journal
from groundstation.runtime.vehicle import Pending, VehicleState, autopilot_payload, raw_payload
from groundstation.station.fleet import Fleet
from groundstation.station.types import StationMode
from groundstation.station.vehicle import VehicleStation

# a pending command is done: (t, vehicle, command, ok, message); `OperatorRequests.resolve`
Resolve = Callable[[float, VehicleState, Pending, bool, str], None]

# what the operator is told when a vehicle's telemetry reports a reset that was not a power-up
RESET_CAUSE_EVENT: dict[ResetCause, tuple[str, str]] = {
    ResetCause.WATCHDOG: ("error", "vehicle reset by its watchdog (the firmware hung)"),
    ResetCause.BROWN_OUT: ("error", "vehicle reset by a brown-out (battery sag?)"),
    ResetCause.EXTERNAL: ("warning", "vehicle reset by its reset pin (button, programmer, DTR)"),
}


class Downlink:
    """Decoding and acting on what the vehicles send.

    Owns no state of its own: what it learns goes into the vehicles' state it is handed
    (`vehicles`, by name: decoder, telemetry, armed, latency, counters), shared with the rest
    of `StationCore`, as do the fleet (a vehicle that reports itself disarmed idles its
    station) and the journal (events, log records). An acknowledgement ends a pending command
    through `resolve` (the operator requests' `resolve`, which answers the request).
    """

    def __init__(
        self,
        vehicles: dict[str, VehicleState],
        fleet: Fleet,
        journal: Journal,
        resolve: Resolve,
    ) -> None:
        self.v = vehicles
        self.fleet = fleet
        self.journal = journal
        self.resolve = resolve

    def station(self, name: str) -> VehicleStation:
        return self.fleet.stations[name]

    def on_rx(self, t: float, name: str, data: bytes) -> None:
        """Bytes that arrived from `name`'s port at `t`: logged, decoded and acted on."""
        v = self.v[name]
        if not data:
            return
        v.rx_bytes.add(t, len(data))
        v.rx_last_t = t
        self.journal.record(v.topics.serial_rx, t, raw_payload(t, data))
        if v.decoder is None:
            return
        for msg in v.decoder.feed(data):
            v.rx_frames.add(t)
            if isinstance(msg, Telemetry):
                back = v.watch.heard(t)  # the 10 Hz stream (an echoed heartbeat is not one)
                if back is not None:
                    msg_up = f"{v.name}: link up again (telemetry after {back.quiet_s:.2f} s)"
                    self.journal.event(t, "info", msg_up, v.name)
                self._telemetry(t, v, msg)
            elif isinstance(msg, CommandAck):
                self._ack(t, v, msg)
            elif isinstance(msg, Heartbeat):
                v.heartbeat_t = t

    def _telemetry(self, t: float, v: VehicleState, m: Telemetry) -> None:
        prev = v.telemetry
        if prev is not None and m.t < prev.t - 0.5:
            self.journal.event(
                t,
                "warning",
                f"{v.name}: vehicle restarted (its clock went from {prev.t:.1f} s to {m.t:.1f} s)",
                v.name,
            )
            v.latency.reset()
            prev = None
        v.telemetry, v.telemetry_t = m, t
        v.armed = m.armed  # the downlink is in order: this frame left after any earlier ack
        v.latency.telemetry(t, m.t, m.last_seq, m.last_seq_t)
        self.journal.record(v.topics.autopilot, t, autopilot_payload(t, m))
        st = self.station(v.name)
        if m.reset_cause is not ResetCause.POWER_ON and (
            prev is None or prev.reset_cause is not m.reset_cause
        ):  # once per (re)connection or vehicle restart: the cause is fixed for a boot
            lvl, text = RESET_CAUSE_EVENT[m.reset_cause]
            self.journal.event(t, lvl, f"{v.name}: {text}", v.name)
        if prev is None:
            self.journal.event(
                t,
                "warning" if m.failsafe.value else "info",
                f"{v.name}: telemetry: {m.mode.name.lower()}, armed {m.armed}, "
                f"failsafe {m.failsafe.name}"
                + (f", calibration {m.calibration_remaining_s:.1f} s left" if m.led_on else ""),
                v.name,
            )
        else:
            if prev.failsafe is not m.failsafe:
                lvl = "info" if m.failsafe.value == 0 else "error"
                self.journal.event(t, lvl, f"{v.name}: failsafe {m.failsafe.name}", v.name)
            if prev.mode is VehicleMode.CALIBRATING and m.mode is not VehicleMode.CALIBRATING:
                self.journal.event(t, "info", f"{v.name}: calibrated, ready to arm", v.name)
            if prev.armed != m.armed:
                self.journal.event(
                    t, "info", f"{v.name}: {'armed' if m.armed else 'disarmed'}", v.name
                )
        if not m.armed and st.mode is not StationMode.IDLE and not self._arm_pending(v):
            st.idle()
            self.journal.event(
                t,
                "warning",
                f"{v.name}: vehicle not armed (failsafe {m.failsafe.name}): station idle; "
                "re-arm to fly",
                v.name,
            )

    def _arm_pending(self, v: VehicleState) -> bool:
        return any(p.command.kind is CommandKind.ARM for p in v.pending.values())

    def _ack(self, t: float, v: VehicleState, ack: CommandAck) -> None:
        p = v.pending.get(ack.seq & 0xFF)
        if p is None or p.command.kind is not ack.kind:
            return
        del v.pending[ack.seq & 0xFF]
        kind = ack.kind.name.lower()
        if ack.accepted:
            if ack.kind is CommandKind.ARM:
                v.armed = True  # before the next telemetry says so
            elif ack.kind in (CommandKind.DISARM, CommandKind.KILL):
                v.armed = False
            extra = f" ({ack.reason})" if ack.reason else ""
            self.resolve(t, v, p, True, f"{v.name}: {kind} accepted{extra}")
            return
        reason = ack.reason or ACK_REASON_TEXT.get(ack.reason_code or AckReason.OTHER, "")
        tl = v.telemetry
        if ack.reason_code is AckReason.CALIBRATING and tl is not None and tl.led_on:
            reason += f" ({tl.calibration_remaining_s:.1f} s left)"
        self.resolve(t, v, p, False, f"{v.name}: {kind} refused by the vehicle: {reason}")
