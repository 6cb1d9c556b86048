"""Error and traffic counters kept by every streaming decoder."""

from __future__ import annotations

from dataclasses import dataclass, replace


@dataclass
class ParserCounters:
    """What a streaming decoder saw. Every byte fed ends up framed, skipped or still pending.

    v1 uses ``frames_ok``, ``bytes_skipped`` and ``implausible``; the other error kinds are v2's.
    """

    bytes_in: int = 0  # bytes fed
    frames_ok: int = 0  # frames decoded and returned
    bytes_skipped: int = 0  # bytes discarded while hunting for a frame (garbage, resync)
    bad_crc: int = 0  # v2: CRC mismatch
    bad_length: int = 0  # v2: known id with the wrong length byte
    oversize: int = 0  # v2: length byte above MAX_PAYLOAD
    unknown_id: int = 0  # v2: intact frame (CRC good) with an id this revision does not know
    unexpected_id: int = 0  # v2: intact frame of a message meant for the other side
    implausible: int = 0  # field out of its wire range (v1: 0xFF-ended window rejected)
    truncated: int = 0  # incomplete frame abandoned by `flush` (link idle)
    auth_missing: int = 0  # v2 with authentication on: an intact frame without a tag
    auth_bad: int = 0  # v2 with authentication on: tag does not verify (forged, wrong key)
    auth_stale: int = 0  # v2 with authentication on: counter not above the highest (replay)

    @property
    def frames_bad(self) -> int:
        """Frames (v1: candidate windows) rejected for any reason."""
        return (
            self.bad_crc
            + self.bad_length
            + self.oversize
            + self.unknown_id
            + self.unexpected_id
            + self.implausible
            + self.truncated
            + self.auth_missing
            + self.auth_bad
            + self.auth_stale
        )

    def snapshot(self) -> ParserCounters:
        """An independent copy."""
        return replace(self)
