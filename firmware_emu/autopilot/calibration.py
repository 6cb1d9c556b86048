"""Level calibration (THESIS-NOTES §6): wait for the IMU bias to settle, then average.

After ``calibration_delay_s`` from boot (or at once, on a CALIBRATE command later than that),
the roll/pitch readings and the three gyros are averaged over ``calibration_window_s`` on a
flat, still surface; the means become the angle offsets and gyro biases the loop subtracts.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

_EPS_S = 1e-9  # accumulated float seconds: see autopilot.TIME_EPS_S


class Calibration:
    """Averaging window over raw (roll, pitch, p, q, r) samples [rad, rad/s]."""

    def __init__(self, start_s: float, window_s: float) -> None:
        self.window_s = window_s
        self.start_s = start_s
        self._sum = np.zeros(5)
        self._n = 0
        self.angle_offsets = (0.0, 0.0)  # (roll, pitch) offsets [rad]
        self.gyro_biases = (0.0, 0.0, 0.0)  # (p, q, r) biases [rad/s]

    def restart(self, start_s: float) -> None:
        """Open a new window at ``start_s``; the old results stay in use until it closes."""
        self.start_s = start_s
        self._sum[:] = 0.0
        self._n = 0

    @property
    def end_s(self) -> float:
        return self.start_s + self.window_s

    def remaining(self, t: float) -> float:
        """Time until the window closes [s]."""
        return max(self.end_s - t, 0.0)

    def add(self, t: float, raw: Sequence[float]) -> bool:
        """Offer one raw sample at ``t``; True once the window has closed and results are set."""
        if t < self.start_s - _EPS_S:
            return False
        if t < self.end_s - _EPS_S:
            self._sum += np.asarray(raw, dtype=float)
            self._n += 1
            return False
        if self._n == 0:  # no samples fell in the window: open a new one now
            self.restart(t)
            return self.add(t, raw)
        mean = self._sum / self._n
        self.angle_offsets = (float(mean[0]), float(mean[1]))
        self.gyro_biases = (float(mean[2]), float(mean[3]), float(mean[4]))
        return True

    @property
    def samples(self) -> int:
        return self._n
