"""Where the twin and the C core disagree: transitions at exact time boundaries.

The C core's clock is integer microseconds (micros()), so "no valid setpoint for 0.5 s" is
exact. The twin compares float seconds with no tolerance, and the lockstep World advances its
clock by accumulation (``t = t + dt``), so ``t_now - t_last`` over exactly 100 ticks comes out
as 0.49999999999999… in about 45 % of the cases: the twin's failsafe then starts one tick
(5 ms) late. The C side is right (the parameter says *after* 0.5 s, i.e. at >= 0.5 s).

Fix for the twin (lead): compare times with a tolerance, as Firmware.outgoing already does
(``t >= self._next_tlm - 1e-9``):
- firmware_emu/autopilot/autopilot.py, Autopilot._update_failsafe: ``silent >=
pr.failsafe_off_after_s``
  -> ``silent >= pr.failsafe_off_after_s - _TIME_EPS_S`` and likewise for
  ``failsafe_descend_after_s``, with a module constant ``_TIME_EPS_S = 1e-9``;
- firmware_emu/autopilot/calibration.py, Calibration.add: ``t < self.start_s`` ->
  ``t < self.start_s - 1e-9`` and ``t < self.end_s`` -> ``t < self.end_s - 1e-9``;
- optionally firmware_emu/sim/world.py, World.step: ``self.t = t + dt`` -> ``self.t = self._k * dt``
  after incrementing ``_k`` (no accumulated drift at all).
The test below failed before the fix (it was a strict xfail) and passes with it.
"""

from __future__ import annotations

import qlcore

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.params import autopilot_params_for
from firmware_emu.autopilot.types import AutopilotMode, FailsafeStage
from firmware_emu.physics.imu import ImuSample
from firmware_emu.physics.vehicles import HORC250
from groundstation.protocol.messages import Command, CommandKind, Setpoint

PARAMS = autopilot_params_for(HORC250, calibration_delay_s=0.1, calibration_window_s=0.1)
DT = 0.005
QL_FS_LEVEL_DESCEND, QL_FS_MOTORS_OFF = 1, 2


def world_clock(n: int) -> list[float]:
    """The lockstep World's tick times: accumulated, t = t + dt."""
    ts = [0.0]
    for _ in range(n):
        ts.append(ts[-1] + DT)
    return ts


def twin_failsafe_ticks(k_last: int, ts: list[float]) -> tuple[int, int]:
    """Ticks at which the twin enters LEVEL_DESCEND and MOTORS_OFF, after a last setpoint (and
    arming) at tick ``k_last`` on the World's clock."""
    ap = Autopilot(PARAMS, t_boot=0.0)
    descend = off = -1
    for k in range(len(ts)):
        t = ts[k]
        if k == k_last:
            ap.handle_setpoint(t, Setpoint(0.0, 0.0, 0.0, 1100.0, 0.0))
            assert ap.handle_command(t, Command(CommandKind.ARM)).accepted
        ap.step(t, ImuSample(t, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        if descend < 0 and ap.failsafe is FailsafeStage.LEVEL_DESCEND:
            descend = k
        if off < 0 and ap.failsafe is FailsafeStage.MOTORS_OFF:
            off = k
            assert ap.mode is AutopilotMode.DISARMED
            break
    return descend, off


def c_failsafe_ticks(k_last: int, n: int) -> tuple[int, int]:
    fw = qlcore.CoreFirmware(PARAMS, "v2", 0)
    descend = off = -1
    for k in range(n + 1):
        t_us = k * 5000
        if k == k_last:
            fw.handle_setpoint(t_us, Setpoint(0.0, 0.0, 0.0, 1100.0, 0.0))
            assert fw.handle_command(t_us, CommandKind.ARM)[1]
        fw.step(t_us, [0.0] * 6)
        fs = fw.status(t_us).failsafe
        if descend < 0 and fs == QL_FS_LEVEL_DESCEND:
            descend = k
        if off < 0 and fs == QL_FS_MOTORS_OFF:
            off = k
            break
    return descend, off


def test_the_c_failsafe_starts_exactly_at_its_delays() -> None:
    for k_last in (60, 61, 77, 150, 333):
        assert c_failsafe_ticks(k_last, 1200) == (k_last + 100, k_last + 400)


K_LATE = [k for k in range(60, 200) if world_clock(k + 100)[k + 100] - world_clock(k)[k] < 0.5]


def test_the_world_clock_really_produces_such_ties() -> None:
    assert len(K_LATE) > 20  # about half of all starting ticks


def test_twin_and_c_enter_the_failsafe_at_the_same_tick_on_the_world_clock() -> None:
    ts = world_clock(1200)
    for k_last in K_LATE[:10]:
        assert twin_failsafe_ticks(k_last, ts) == c_failsafe_ticks(k_last, 1200)
