"""Telemetry from an autopilot status snapshot (pure: time is an argument).

The protocol package does not import firmware_emu; `StatusLike` names the fields of its
`AutopilotStatus` that telemetry needs, and the enums are mapped by member name.
"""

from __future__ import annotations

import enum
from typing import Protocol

from groundstation.protocol.counters import ParserCounters
from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.messages import Failsafe, ResetCause, Telemetry, VehicleMode


class StatusLike(Protocol):
    @property
    def mode(self) -> enum.Enum: ...
    @property
    def led_on(self) -> bool: ...
    @property
    def calibration_remaining_s(self) -> float: ...
    @property
    def armed(self) -> bool: ...
    @property
    def failsafe_stage(self) -> enum.Enum: ...
    @property
    def attitude(self) -> tuple[float, float, float]: ...
    @property
    def rates(self) -> tuple[float, float, float]: ...
    @property
    def pulses_us(self) -> tuple[float, ...]: ...
    @property
    def last_seq(self) -> int | None: ...
    @property
    def last_seq_t(self) -> float | None: ...
    @property
    def loop_count(self) -> int: ...


class TelemetryBuilder:
    """Builds successive `Telemetry` frames: numbers them and measures the loop rate.

    The loop rate is the change in ``status.loop_count`` over the change in ``t`` since the
    previous `build` (0 on the first). ``reset_cause``: why the vehicle last reset, the same
    in every frame of this boot (the board reads it once at start-up).
    """

    def __init__(self, reset_cause: ResetCause = ResetCause.POWER_ON) -> None:
        self.reset_cause = ResetCause(reset_cause)
        self._prev: tuple[float, int] | None = None
        self._rate_hz = 0.0
        self._seq = 0

    def build(self, t: float, status: StatusLike, link: ParserCounters | None = None) -> Telemetry:
        """Telemetry at vehicle time ``t`` [s]; ``link``: the vehicle decoder's counters."""
        if self._prev is not None and t > self._prev[0]:
            self._rate_hz = (status.loop_count - self._prev[1]) / (t - self._prev[0])
        self._prev = (t, status.loop_count)
        pulses = tuple(float(p) for p in status.pulses_us)
        if len(pulses) != 4:
            raise ProtocolError(
                f"telemetry carries 4 motor pulses, the status has {len(pulses)}; "
                "send one telemetry stream per quadrotor autopilot"
            )
        link = link if link is not None else ParserCounters()
        seq = self._seq
        self._seq = (self._seq + 1) & 0xFF
        return Telemetry(
            t=t,
            mode=VehicleMode[status.mode.name],
            led_on=status.led_on,
            calibration_remaining_s=status.calibration_remaining_s,
            armed=status.armed,
            failsafe=Failsafe[status.failsafe_stage.name],
            attitude=status.attitude,
            rates=status.rates,
            pulses_us=(pulses[0], pulses[1], pulses[2], pulses[3]),
            loop_rate_hz=max(self._rate_hz, 0.0),
            frames_good=link.frames_ok,
            frames_bad=link.frames_bad,
            bytes_skipped=link.bytes_skipped,
            last_seq=status.last_seq,
            last_seq_t=status.last_seq_t,
            seq=seq,
            reset_cause=self.reset_cause,
        )
