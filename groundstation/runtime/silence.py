"""Link loss seen from the frames: a vehicle whose port is open but that has stopped talking.

A port that closes or fails is lost at once (`runtime.links`). A vehicle whose firmware hangs
keeps its port open and goes quiet: it sends telemetry at 10 Hz, so ``timeout_s`` (0.3 s:
three telemetry periods) without a telemetry frame is a lost link, as a ground station that
watches heartbeats would call it. Heartbeats and acks do not count: a port that echoes the
station's own frames (pyserial's loop://) would otherwise seem alive. The APM's watchdog resets
a hung loop after 64 ms and its telemetry is back about 0.4 s after the last frame before the
hang (measured on the ELF under simavr), so the hang shows as link lost, then the reboot as a
watchdog reset in the telemetry. The watch starts at the first telemetry frame: a vehicle that
has never sent one (a v1 vehicle sends none) is "connected", not lost.

Pure: times are arguments; `FrameWatch.check` returns the transition for the caller to report.
"""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_TIMEOUT_S = 0.3


@dataclass(frozen=True)
class SilenceChange:
    """The watch went silent (``silent``) or heard frames again, at ``t`` after ``quiet_s``."""

    t: float
    silent: bool
    quiet_s: float


class FrameWatch:
    """When a vehicle's telemetry stops for longer than ``timeout_s`` [s], and starts again."""

    def __init__(self, timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        if not timeout_s > 0.0:
            raise ValueError(f"the link timeout must be positive, got {timeout_s} s")
        self.timeout_s = timeout_s
        self.last_frame_t: float | None = None
        self.silent = False
        self.silences = 0  # how many times it went silent

    def heard(self, t: float) -> SilenceChange | None:
        """A telemetry frame arrived at ``t``; the end of a silence if there was one."""
        prev, self.last_frame_t = self.last_frame_t, t
        if not self.silent:
            return None
        self.silent = False
        return SilenceChange(t, False, 0.0 if prev is None else t - prev)

    def check(self, t: float) -> SilenceChange | None:
        """At ``t``: the start of a silence, once, if no frame came for ``timeout_s``."""
        last = self.last_frame_t
        if self.silent or last is None or t - last <= self.timeout_s:
            return None
        self.silent = True
        self.silences += 1
        return SilenceChange(t, True, t - last)

    def reset(self) -> None:
        """The port closed or reopened: wait for a first frame again."""
        self.last_frame_t = None
        self.silent = False
