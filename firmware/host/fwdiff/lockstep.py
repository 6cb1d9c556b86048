"""Lockstep flight: the twin (firmware_emu Firmware + Autopilot) and the C core (qlcore)
fly one `Scenario` tick by tick on the same uplink bytes and IMU samples; the first tick
where they disagree raises `MismatchError`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fwdiff.compare import MismatchError, _compare_outgoing, _compare_state
from fwdiff.scenario import Report, Scenario, _ground_script

# Times: the C side runs on integer microseconds, the twin on float seconds (t_us / 1e6). The
# scenario keeps the two clocks' events apart so that no comparison is an exact tie (which
# float seconds could resolve either way): boot ≡ 3, loop ticks ≡ 0 and receive times ≡ 1
# (mod 10 µs), and ticks avoid ≡ 500 (mod 1000 µs) (millisecond rounding of telemetry time).

STEP_US = 5000


def run_firmware_scenario(sc: Scenario, c_params_overrides: dict | None = None) -> Report:
    """Fly one scenario through the twin (Firmware + Autopilot) and the C core in lockstep;
    raise MismatchError at the first tick where they disagree."""
    import qlcore

    from firmware_emu.autopilot.autopilot import Autopilot
    from firmware_emu.autopilot.comms import Firmware, FirmwareConfig
    from firmware_emu.autopilot.params import autopilot_params_for
    from firmware_emu.physics.imu import ImuSample
    from firmware_emu.physics.vehicles import HORC250
    from groundstation.protocol import v1, v2
    from groundstation.protocol.messages import Command, Setpoint
    from groundstation.protocol.parser import ground_decoder

    rng = np.random.default_rng(sc.seed)
    params = autopilot_params_for(
        HORC250,
        calibration_delay_s=sc.calibration_delay_s,
        calibration_window_s=sc.calibration_window_s,
    )
    c_params = dataclasses.replace(params, **c_params_overrides) if c_params_overrides else params
    boot_us = 10 * int(rng.integers(0, 100_000)) + 3
    py_ap = Autopilot(params, t_boot=boot_us / 1e6)
    from groundstation.protocol.messages import ResetCause

    cause = ResetCause(sc.reset_cause)
    py = Firmware(py_ap, FirmwareConfig(protocol=sc.protocol, reset_cause=cause))
    cc = qlcore.CoreFirmware(c_params, sc.protocol, boot_us, reset_cause=int(cause))
    n_ticks = int(sc.seconds * 1e6 / STEP_US)
    end_us = boot_us + n_ticks * STEP_US
    script = _ground_script(sc, rng, boot_us, end_us)
    # ---- the uplink byte stream: frames queued at their send time, drained like a UART
    pending = bytearray()
    direct: list[tuple[int, object]] = []
    si = 0
    dec_py, dec_c = ground_decoder(), ground_decoder()
    rep = Report()
    truth = np.zeros(6)
    prev = (py_ap.mode.name, py_ap.failsafe.name)
    for k in range(n_ticks):
        t = 10 * ((boot_us + k * STEP_US) // 10) + 10 * int(rng.integers(-40, 41))
        if t % 1000 == 500:
            t += 10
        t_rx = t - 9
        while si < len(script) and script[si][0] <= t_rx:
            msg = script[si][1]
            si += 1
            if sc.protocol == "v2":
                frame = bytearray(v2.encode(msg))
            elif isinstance(msg, Setpoint):
                frame = bytearray(v1.encode_setpoint(msg))
            else:
                if sc.direct_commands and isinstance(msg, Command):
                    direct.append((t_rx, msg))
                continue
            for i in range(len(frame)):
                if rng.random() < sc.corruption:
                    frame[i] ^= 1 << int(rng.integers(0, 8))
            pending += frame
            if rng.random() < 0.01:
                pending += rng.integers(0, 256, int(rng.integers(1, 12)), dtype=np.uint8).tobytes()
        n = min(len(pending), int(rng.poisson(10)))
        data = bytes(pending[:n])
        del pending[:n]
        # ---- receive: bytes -> parser -> autopilot -> acks
        r_py = py.receive(t_rx / 1e6, data)
        r_c = cc.receive(t_rx, data)
        if r_py != r_c:
            raise MismatchError(f"tick {k} t={t_rx} µs: acks {r_py.hex()} vs {r_c.hex()}")
        rep.acks += len(r_py) // (v2.OVERHEAD + v2.PAYLOAD_LEN[v2.MsgId.ACK])
        for t_cmd, cmd in direct:
            a_py = py_ap.handle_command(t_cmd / 1e6, cmd)  # type: ignore[arg-type]
            a_c = cc.handle_command(t_cmd, int(cmd.kind))  # type: ignore[attr-defined]
            code = int(v2.ack_reason_code(a_py))
            if (int(a_py.kind), a_py.accepted, code) != a_c:
                raise MismatchError(f"tick {k}: direct command {cmd}: {a_py} vs {a_c}")
        direct.clear()
        # ---- outgoing: telemetry 10 Hz, heartbeat 1 Hz
        o_py, o_c = py.outgoing(t / 1e6), cc.outgoing(t)
        m_py, m_c = list(dec_py.feed(o_py)), list(dec_c.feed(o_c))
        _compare_outgoing(k, t, m_py, m_c, rep)
        # ---- IMU sample and loop step
        truth[:2] = np.clip(truth[:2] + rng.normal(0, 0.01, 2), -0.5, 0.5)
        truth[2] += rng.normal(0, 0.01)
        truth[3:] = rng.normal(0, 0.6, 3)
        imu = [float(np.float32(x)) for x in truth + rng.normal(0, 0.003, 6)]
        u = rng.random()
        if u < 0.002:
            imu[int(rng.integers(0, 6))] = float(rng.choice([np.nan, np.inf, -np.inf]))
        elif u < 0.004:
            imu[int(rng.integers(3, 6))] = float(np.float32(rng.choice([-60.0, 60.0])))
        elif u < 0.006:
            imu[0] = float(np.float32(imu[0] + rng.choice([-2 * np.pi, 2 * np.pi])))
        trig = None
        if sc.trig:
            pairs = ((0, np.sin), (0, np.cos), (1, np.sin), (1, np.cos))
            with np.errstate(invalid="ignore"):
                trig = [float(np.float32(f(imu[i]))) for i, f in pairs]
        p_py = py_ap.step(t / 1e6, ImuSample(t / 1e6, *imu))
        p_c = cc.step(t, imu, trig)
        _compare_state(k, t, py_ap, cc, p_py, p_c, rep)
        now = (py_ap.mode.name, py_ap.failsafe.name)
        if now != prev:
            rep.transitions.append((k, *now))
            prev = now
        rep.armed_ticks += py_ap.mode.name == "ARMED"
        rep.levels.add(py_ap.failsafe.name)
        rep.ticks += 1
    rep.setpoints_accepted = py_ap.status(0.0).setpoints_accepted
    rep.setpoints_rejected = py_ap.status(0.0).setpoints_rejected
    return rep
