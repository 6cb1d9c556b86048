"""A coupling pair as the ground station knows it: data, the way a lab would measure it.

Two vehicles that carry the magnetic coupling assembly (thesis 3.1) are a *pair*: the upper
docks on the lower from above. What the station needs of them, beyond their own
`VehicleConfig`, is a handful of numbers (`PairData`):

- each vehicle's mass and hover pulse *with* its assembly (it flies heavier);
- the coupled stack's mass m_T and common hover pulse (the joint controller's thrust map,
  THESIS-NOTES §8), and whether the lower's motors stay on once coupled;
- the linkage offset (upper CG above lower CG when coupled);
- the downwash table: the lower's thrust factor η(dz, lateral) under the upper's wake (the
  feed-forward of `control.downwash`).

On hardware these are bench measurements (a hover pulse read at a steady hover, the stack's
scale weight, a thrust stand under a hovering vehicle). For the HORC250 pair the shipped file
`horc250_pair.json` was computed by the emulator's models (`firmware-emu pair-data`); a test
recomputes it and compares, so the two cannot drift apart. The ground station never imports
the emulator.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from groundstation.control.downwash import DownwashMap
from groundstation.control.intercept import InterceptParams
from groundstation.control.joint import JointParams
from groundstation.control.thrust_map import ThrustMap
from groundstation.scenarios.errors import PairError
from groundstation.station.config import VehicleConfig
from groundstation.station.types import StationConfig

HORC250_PAIR_FILE = "horc250_pair.json"


@dataclass(frozen=True)
class PairData:
    """Numbers of a coupling pair (see the module docstring); SI, pulses in µs."""

    upper_mass_kg: float  # the upper vehicle with its assembly [kg]
    upper_hover_pulse_us: float
    lower_mass_kg: float  # the lower vehicle with its assembly [kg]
    lower_hover_pulse_us: float
    stack_mass_kg: float  # m_T, both vehicles and assemblies [kg]
    stack_hover_pulse_us: float  # common collective pulse of the coupled hover [µs]
    linkage_offset_m: float  # upper CG above lower CG when coupled [m]
    lower_active: bool  # the lower's motors stay on once coupled
    downwash_dz_m: tuple[float, ...]
    downwash_lateral_m: tuple[float, ...]
    downwash_factor: tuple[tuple[float, ...], ...]  # [i][j] at dz_m[i], lateral_m[j]
    pulse_min_us: float = 1100.0
    pulse_max_us: float = 2000.0
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("upper_mass_kg", "lower_mass_kg", "stack_mass_kg", "linkage_offset_m"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v > 0.0):
                raise PairError(f"pair data: {name} must be a number > 0, got {v!r}")
        for name in ("upper_hover_pulse_us", "lower_hover_pulse_us", "stack_hover_pulse_us"):
            v = getattr(self, name)
            if not (self.pulse_min_us < v < self.pulse_max_us):
                raise PairError(
                    f"pair data: {name} = {v!r} µs is outside the ESC range "
                    f"({self.pulse_min_us:g}, {self.pulse_max_us:g}) µs"
                )
        if not (self.downwash_dz_m and self.downwash_lateral_m):
            raise PairError("pair data: the downwash table is empty; it needs dz_m and lateral_m")
        table = (
            *self.downwash_dz_m,
            *self.downwash_lateral_m,
            *(x for r in self.downwash_factor for x in r),
        )
        if not all(math.isfinite(x) for x in table):
            raise PairError("pair data: the downwash table holds a NaN or infinite number")
        self.downwash()  # the table's shape and axes (ControlError → PairError)

    def downwash(self) -> DownwashMap:
        try:
            return DownwashMap(self.downwash_dz_m, self.downwash_lateral_m, self.downwash_factor)
        except ValueError as e:
            raise PairError(f"pair data: {e}") from e

    # -- file form -------------------------------------------------------------------------
    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PairData:
        try:
            fields = dict(d)
            fields["downwash_dz_m"] = tuple(float(x) for x in fields["downwash_dz_m"])
            fields["downwash_lateral_m"] = tuple(float(x) for x in fields["downwash_lateral_m"])
            fields["downwash_factor"] = tuple(
                tuple(float(x) for x in row) for row in fields["downwash_factor"]
            )
            return cls(**fields)
        except PairError:
            raise
        except (KeyError, TypeError, ValueError) as e:  # ValueError: float("abc"), dict("ab")
            raise PairError(f"pair data: {e}") from e

    @classmethod
    def load(cls, path: str | Path | None = None) -> PairData:
        """A pair file; None: the shipped HORC250 pair."""
        try:
            if path is None:
                text = resources.files(__package__).joinpath(HORC250_PAIR_FILE).read_text()
            else:
                text = Path(path).read_text()
            return cls.from_dict(json.loads(text))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise PairError(f"pair file {path or HORC250_PAIR_FILE}: {e}") from e


@dataclass(frozen=True)
class PairConfig:
    """Which two of the station's vehicles are the pair, and their data."""

    upper: str
    lower: str
    data: PairData

    @classmethod
    def parse(cls, text: str, data: PairData | None = None) -> PairConfig:
        """``UPPER:LOWER`` (the command line's ``--pair quad1:quad2``)."""
        parts = text.split(":")
        if len(parts) != 2 or not all(parts) or parts[0] == parts[1]:
            raise PairError(f"--pair wants UPPER:LOWER (two different vehicles), got {text!r}")
        return cls(parts[0], parts[1], data if data is not None else PairData.load())

    def vehicle_config(self, base: VehicleConfig) -> VehicleConfig:
        """``base`` with the mass and hover pulse of its assembly, if it is in the pair."""
        d = self.data
        if base.name == self.upper:
            m, p = d.upper_mass_kg, d.upper_hover_pulse_us
        elif base.name == self.lower:
            m, p = d.lower_mass_kg, d.lower_hover_pulse_us
        else:
            return base
        return replace(
            base, mass_kg=m, hover_pulse_us=p, source=f"{base.source}; with coupling assembly"
        )

    def station_config(self, base: VehicleConfig) -> StationConfig:
        """The station options of ``base``: the pair's lower gets the downwash feed-forward."""
        cfg = base.station_config()
        if base.name == self.lower:
            return replace(cfg, downwash=self.data.downwash())
        return cfg

    def joint(self, limits: Any = None) -> JointParams:
        d = self.data
        tmap = ThrustMap.tuned_for_hover(
            d.stack_mass_kg,
            d.stack_hover_pulse_us,
            pulse_min_us=d.pulse_min_us,
            pulse_max_us=d.pulse_max_us,
        )
        extra = {} if limits is None else {"limits": limits}
        return JointParams(d.stack_mass_kg, tmap, d.lower_active, d.linkage_offset_m, **extra)

    def intercept(self, base: InterceptParams | None = None) -> InterceptParams:
        return replace(base or InterceptParams(), linkage_offset_m=self.data.linkage_offset_m)
