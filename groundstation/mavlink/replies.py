"""What the bridge answers clients with: COMMAND_ACK and STATUSTEXT, queued until sent.

`Replies` owns the queue of (system id, message) and the STATUSTEXT id counter; `statustext`
splits a long text into MAVLink 2 chunks of 50 characters.
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import common as mav

STATUSTEXT_LEN = 50

Outgoing = tuple[int, Any]  # (system id, a pymavlink message object)


def _ascii(text: str) -> str:
    return text.replace("…", "..").replace("→", "->").encode("ascii", "replace").decode()


def statustext(severity: int, text: str, text_id: int) -> list[Any]:
    """STATUSTEXT messages for `text`: one, or MAVLink 2 chunks of 50 characters with `text_id`
    (a non-zero id shared by the chunks, `chunk_seq` counting them) when it is longer."""
    raw = _ascii(text).encode()
    if len(raw) <= STATUSTEXT_LEN:
        return [mav.MAVLink_statustext_message(severity, raw, 0, 0)]
    chunks = [raw[i : i + STATUSTEXT_LEN] for i in range(0, len(raw), STATUSTEXT_LEN)]
    return [mav.MAVLink_statustext_message(severity, c, text_id, k) for k, c in enumerate(chunks)]


class Replies:
    """Answers and texts to send, in order (`take` empties the queue)."""

    def __init__(self) -> None:
        self._out: list[Outgoing] = []
        self._text_id = 0

    def ack(self, sysid: int, command: int, result: int, client: tuple[int, int]) -> None:
        msg = mav.MAVLink_command_ack_message(command, result, 0, 0, client[0], client[1])
        self._out.append((sysid, msg))

    def text(self, sysid: int, severity: int, text: str) -> None:
        self._text_id = self._text_id % 0xFFFF + 1
        self._out += [(sysid, m) for m in statustext(severity, text, self._text_id)]

    def take(self) -> list[Outgoing]:
        out, self._out = self._out, []
        return out
