"""The bridge as the runtime runs it: `MavlinkBridge` (the decisions) joined to `MavlinkLink`
(the connection), with one call per place in the runtime's loop. It decides nothing; it reads
the wall clock for the signing timestamps (`signing.signing_stamp`).

    receive(t)            messages from clients → the runtime's requests (for StationCore.handle)
    operator(t, req)      every request from the UI, before the runtime handles it (kill latch)
    publish(t, evs, res)  the runtime's events and answers: ours become COMMAND_ACK/STATUSTEXT,
                          the rest are handed back for the UI
    snapshot(t, snap)     the newest state
    take_notes()          the audit's lines (every command, its source, accepted or refused)
    flush(t)              send what is due (answers, texts, the periodic streams)
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from groundstation.bus import EventRecord, RequestResult, Snapshot, UiRequest
from groundstation.mavlink.bridge import MavlinkBridge
from groundstation.mavlink.link import MavlinkLink
from groundstation.mavlink.settings import BridgeSettings
from groundstation.mavlink.signing import signing_stamp


class MavlinkEndpoint:
    """Owns the bridge and its link (see the module docstring)."""

    def __init__(
        self, url: str, vehicles: Sequence[str], settings: BridgeSettings | None = None
    ) -> None:
        s = settings or BridgeSettings()
        self.bridge = MavlinkBridge(vehicles, s)
        self.link = MavlinkLink(url, self.bridge.sysids.values(), s.signing_key, s.link_id)
        self.url = url

    def fileno(self) -> int | None:
        return self.link.fileno()

    def receive(self, t: float) -> list[UiRequest]:
        out: list[UiRequest] = []
        stamp = signing_stamp(time.time())
        for m, source in self.link.poll():
            out += self.bridge.on_message(t, m, source, stamp)
            if self.bridge.accepted:
                self.link.admit(source)  # with signing, udpin answers only who passed it
        return out

    def operator(self, t: float, req: UiRequest) -> None:
        self.bridge.on_operator(t, req)

    def publish(
        self, t: float, events: Sequence[EventRecord], results: Sequence[RequestResult]
    ) -> list[RequestResult]:
        for ev in events:
            self.bridge.on_event(t, ev)
        return [r for r in results if not self.bridge.on_result(t, r)]

    def snapshot(self, t: float, snap: Snapshot) -> None:
        self.bridge.on_snapshot(t, snap)

    def take_notes(self) -> list[str]:
        return self.bridge.take_notes()

    def flush(self, t: float) -> None:
        self.link.send(self.bridge.poll(t))

    def close(self) -> None:
        self.link.close()
