"""Downwash feed-forward: the thrust a vehicle loses under another one, as a lookup table.

A vehicle flying under another one sits in its slipstream and, at the same rotor speed, makes
less thrust: half as much, coaxially 0.15 m under a HORC quad, by the wake model of
`firmware_emu.coupling.wake` (thesis 2.3.3). A PD would answer with a sag of ``g (1/η − 1)/Kp``
metres,
several metres here, so the ground station, which tracks both vehicles, divides the lower's
collective thrust by the predicted factor η̂: it flies with an effective mass ``m/η̂``.

The table is data: the mean thrust factor of the lower's rotors against the vertical and lateral
CG-to-CG offsets, for two hovering vehicles at equal yaw. Here it is built by the emulator from
its wake model (`firmware_emu.sim.coupling.downwash_map`); on real vehicles it would be measured.
The ground station never imports the emulator. Pure.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from groundstation.control.errors import ControlError


@dataclass(frozen=True)
class DownwashMap:
    """η(dz, r): thrust factor [-] at vertical separation dz > 0 and lateral offset r [m]."""

    dz_m: tuple[float, ...]  # increasing
    lateral_m: tuple[float, ...]  # increasing, from 0
    factor: tuple[tuple[float, ...], ...]  # factor[i][j] at dz_m[i], lateral_m[j]
    min_factor: float = 0.3  # never divide thrust by less than this

    def __post_init__(self) -> None:
        if len(self.factor) != len(self.dz_m) or any(
            len(row) != len(self.lateral_m) for row in self.factor
        ):
            raise ControlError("downwash table must be len(dz_m) rows of len(lateral_m)")
        if list(self.dz_m) != sorted(self.dz_m) or list(self.lateral_m) != sorted(self.lateral_m):
            raise ControlError("downwash table axes must increase")

    @classmethod
    def from_function(
        cls,
        fn: Callable[[float, float], float],
        dz_m: Sequence[float],
        lateral_m: Sequence[float],
    ) -> DownwashMap:
        """Tabulate ``fn(dz, lateral) -> factor``."""
        rows = tuple(tuple(float(fn(dz, r)) for r in lateral_m) for dz in dz_m)
        return cls(tuple(float(d) for d in dz_m), tuple(float(r) for r in lateral_m), rows)

    def at(self, dz: float, lateral: float) -> float:
        """Bilinear interpolation; 1 outside the table (below, far above or laterally clear)."""
        if not (math.isfinite(dz) and math.isfinite(lateral)):
            return 1.0
        if dz <= 0.0 or dz > self.dz_m[-1] or lateral > self.lateral_m[-1]:
            return 1.0
        dz_m, lateral_m, table = self._arrays
        dz = max(dz, self.dz_m[0])
        rows = [float(np.interp(lateral, lateral_m, table[i])) for i in range(len(self.dz_m))]
        return max(self.min_factor, float(np.interp(dz, dz_m, rows)))

    @cached_property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The axes and the table as the float64 arrays `np.interp` makes of them on every call
        (built once: the station looks the factor up at 20 Hz)."""
        return (
            np.asarray(self.dz_m, dtype=np.float64),
            np.asarray(self.lateral_m, dtype=np.float64),
            np.asarray(self.factor, dtype=np.float64),
        )
