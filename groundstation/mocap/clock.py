"""groundstation.mocap.clock."""

from __future__ import annotations

import math
from collections import deque


class ClockMapper:
    """Maps a remote clock onto the local one by the lower envelope of (local rx − remote).

    A remote clock that jumps back (the vehicle or emulator restarted) or forward by more than
    `jump_s` restarts the estimate; the envelope is a sliding-window minimum over `window_s`.
    """

    def __init__(self, window_s: float = 10.0, jump_s: float = 0.5) -> None:
        self.window_s = window_s
        self.jump_s = jump_s
        self._q: deque[tuple[float, float]] = deque()  # (local t, offset), offsets increasing
        self._last_remote: float | None = None
        self.resets = 0

    def reset(self) -> None:
        self._q.clear()
        self._last_remote = None

    def observe(self, t_local: float, t_remote: float) -> bool:
        """Fold in a sample; True if it restarted the estimate (a clock jump)."""
        off = t_local - t_remote
        jumped = self._last_remote is not None and (
            t_remote < self._last_remote - 1e-6  # went back: restarted
            or off < self.offset() - self.jump_s  # ran ahead of our clock: jumped forward
        )
        if jumped:
            self.resets += 1
            self.reset()
        self._last_remote = t_remote
        while self._q and self._q[-1][1] >= off:
            self._q.pop()
        self._q.append((t_local, off))
        while len(self._q) > 1 and self._q[0][0] < t_local - self.window_s:
            self._q.popleft()
        return jumped

    def offset(self) -> float:
        """Current min(local − remote) [s]; NaN before the first sample."""
        return self._q[0][1] if self._q else math.nan

    def to_local(self, t_remote: float) -> float:
        off = self.offset()
        return t_remote + (0.0 if math.isnan(off) else off)
