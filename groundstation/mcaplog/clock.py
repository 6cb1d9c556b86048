"""Where a log's clock starts, so that logs written by different processes can be merged.

Each real-time program logs on its own clock: the ground-station runtime from its loop's start,
`firmware-emu serve` from its world's start (in `--emulate` runs they start ~0.5 s apart). Each
writes, once its clock's zero is fixed, a metadata record ``clock`` with that zero on
CLOCK_MONOTONIC (one clock for every process of a boot), on the Unix clock, and the boot id.
Merging, `shift_ns` moves one log's times onto another's: exact on the monotonic clock for the
same boot, to NTP's accuracy on the Unix clock otherwise. Lockstep logs (simulated time) carry
no such record and are merged as they are.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

CLOCK_METADATA = "clock"


def _boot_id() -> str:
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return ""


@dataclass(frozen=True)
class ClockOrigin:
    """The instant a log's t = 0 stands for."""

    monotonic_ns: int  # CLOCK_MONOTONIC at t = 0 [ns]
    unix_ns: int  # the Unix time at t = 0 [ns]
    boot_id: str  # the monotonic clock is comparable only within one boot

    @classmethod
    def now_for(cls, monotonic_s: float) -> ClockOrigin:
        """The origin of a clock whose zero was ``time.monotonic()`` = ``monotonic_s``."""
        mono_ns = round(monotonic_s * 1e9)
        unix_ns = time.time_ns() - (time.monotonic_ns() - mono_ns)
        return cls(mono_ns, unix_ns, _boot_id())

    def metadata(self) -> dict[str, str]:
        return {
            "monotonic_origin_ns": str(self.monotonic_ns),
            "unix_origin_ns": str(self.unix_ns),
            "boot_id": self.boot_id,
        }

    @classmethod
    def parse(cls, meta: dict[str, str]) -> ClockOrigin | None:
        try:
            return cls(
                int(meta["monotonic_origin_ns"]),
                int(meta["unix_origin_ns"]),
                meta.get("boot_id", ""),
            )
        except (KeyError, ValueError):
            return None

    def shift_ns(self, onto: ClockOrigin) -> int:
        """What to add to this log's times to put them on ``onto``'s clock [ns]."""
        if self.boot_id and self.boot_id == onto.boot_id:
            return self.monotonic_ns - onto.monotonic_ns
        return self.unix_ns - onto.unix_ns


def read_clock(path: str | Path) -> ClockOrigin | None:
    """The log's clock origin, or None (a lockstep log, an older log, or none written). Read
    from the records outside chunks (`reader.read_metadata`): a crashed log's too."""
    from groundstation.mcaplog.reader import read_metadata  # reader imports this module

    meta = read_metadata(path, CLOCK_METADATA)
    return ClockOrigin.parse(meta) if meta else None


def clock_shifts(paths: list[str | Path] | list[Path]) -> list[int]:
    """What to add to each log's times to put them all on one clock [ns], as replay merges
    them: each log that records its origin moves onto the first such log's clock; the others
    (lockstep, older logs) stay as they are (0)."""
    origins = [read_clock(p) for p in paths]
    ref = next((o for o in origins if o is not None), None)
    return [0 if o is None or ref is None else o.shift_ns(ref) for o in origins]
