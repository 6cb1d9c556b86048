"""Errors of `firmware_emu.faults`: one root, `FaultError`."""

from __future__ import annotations


class FaultError(ValueError):
    """A fault that cannot be applied as given (a ValueError: a usage error at the CLI)."""


class FaultSpecError(FaultError):
    """A `--fault` spec that does not parse: where (`position`, 0-based) and why (`reason`)."""

    def __init__(self, spec: str, position: int, reason: str) -> None:
        self.spec = spec
        self.position = position
        self.reason = reason
        super().__init__(
            f"--fault {spec!r}: at character {position + 1}: {reason}\n"
            f"    {spec}\n    {' ' * position}^\n"
            "  syntax: KIND[=VALUE][@WHEN][:VEHICLE], e.g. loss=5% ber=1e-4 latency=20ms±5ms "
            "outage@30s+3s:quad1 outage@~60s+2s mocap-dropout@40s+2s:quad2 restart@60s"
        )
