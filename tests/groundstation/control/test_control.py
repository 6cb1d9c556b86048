"""groundstation.control: PD, small-angle inversion, limits, thrust map, frames, composition."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.control.errors import ControlError
from groundstation.control.frames import body_to_imu, imu_to_body, wrap_angle
from groundstation.control.highlevel import HighLevelController, HLParams
from groundstation.control.inversion import AttitudeThrust, invert_small_angle
from groundstation.control.limits import Limits, apply_limits
from groundstation.control.pd import PDGains, pd_acceleration
from groundstation.control.thrust_map import ThrustMap
from groundstation.protocol.messages import Setpoint

G = 9.81
MASS = 0.52  # HORC quad [kg]
HOVER_PULSE = 1500.0  # [µs]


def rotation_body_to_inertial(phi: float, theta: float, psi: float) -> np.ndarray:
    """R of THESIS-NOTES §1 (2.1), Z-Y-X Euler, written out independently of the code."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st_ = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [ct * cp, sf * st_ * cp - cf * sp, cf * st_ * cp + sf * sp],
            [ct * sp, sf * st_ * sp + cf * cp, cf * st_ * sp - sf * cp],
            [-st_, sf * ct, cf * ct],
        ]
    )


def exact_acceleration(roll: float, pitch: float, yaw: float, thrust_n: float) -> np.ndarray:
    """Translation (2.2): a = R e3 T/m − g e3, no small-angle approximation."""
    r = rotation_body_to_inertial(roll, pitch, yaw)
    return r @ np.array([0.0, 0.0, 1.0]) * thrust_n / MASS - np.array([0.0, 0.0, G])


def printed_thesis_inversion(a: np.ndarray, yaw: float) -> AttitudeThrust:
    """The roll formula as PRINTED in the thesis, φ = (a_x cψ − a_y sψ)/g (wrong)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return AttitudeThrust(
        roll=(a[0] * c - a[1] * s) / G,
        pitch=(a[0] * c + a[1] * s) / G,
        thrust_n=MASS * (G + a[2]),
    )


def small_accelerations(magnitude: float) -> list[np.ndarray]:
    dirs = [(1, 0, 0), (0, 1, 0), (1, 1, 0), (-1, 0.5, 0), (0.3, -1, 0.2), (1, 1, 1)]
    return [magnitude * np.array(d, float) / np.linalg.norm(d) for d in dirs]


def relative_error(att: AttitudeThrust, yaw: float, a: np.ndarray) -> float:
    a_real = exact_acceleration(att.roll, att.pitch, yaw, att.thrust_n)
    return float(np.linalg.norm(a_real - a) / np.linalg.norm(a))


def make_params(**kw: object) -> HLParams:
    base: dict[str, object] = dict(
        gains=PDGains(kp=(1.0, 1.0, 1.0), kd=(1.5, 1.5, 1.5)),
        mass_kg=MASS,
        thrust_map=ThrustMap.tuned_for_hover(MASS, HOVER_PULSE),
        limits=Limits(),
    )
    base.update(kw)
    return HLParams(**base)  # type: ignore[arg-type]


# --- PD -------------------------------------------------------------------------------------


def test_pd_is_kp_times_position_error_plus_kd_times_velocity_error() -> None:
    gains = PDGains(kp=(1.0, 2.0, 3.0), kd=(0.5, 0.5, 1.0))
    a = pd_acceleration(gains, pos=(1, 2, 3), vel=(0.1, 0, -0.2), pos_sp=(2, 0, 3))
    # e = (1, −2, 0), e_v = (−0.1, 0, 0.2)
    np.testing.assert_allclose(a, [1.0 - 0.05, -4.0, 0.2], atol=1e-12)


def test_pd_adds_feed_forward_and_velocity_set_point() -> None:
    gains = PDGains.uniform(kp=2.0, kd=1.0)
    a = pd_acceleration(
        gains, pos=np.zeros(3), vel=np.zeros(3), pos_sp=np.zeros(3), vel_sp=(1, 0, 0),
        acc_ff=(0, 0, -0.5),
    )  # fmt: skip
    np.testing.assert_allclose(a, [1.0, 0.0, -0.5])


def test_gains_from_natural_frequency_are_critically_damped() -> None:
    g = PDGains.from_natural_frequency((2.0, 2.0, 3.0))
    assert g.kp == (4.0, 4.0, 9.0)
    assert g.kd == (4.0, 4.0, 6.0)  # kd² = 4 kp: critical damping


@pytest.mark.parametrize(
    "kp, kd", [((1.0, 1.0), (1.0, 1.0, 1.0)), ((1.0, -1.0, 1.0), (1.0, 1.0, 1.0))]
)
def test_bad_gains_are_rejected(kp: tuple[float, ...], kd: tuple[float, ...]) -> None:
    with pytest.raises(ControlError):
        PDGains(kp=kp, kd=kd)  # type: ignore[arg-type]


def test_non_finite_measurement_is_an_error_not_a_command() -> None:
    with pytest.raises(ControlError, match="pos must be finite"):
        pd_acceleration(PDGains.uniform(1, 1), (math.nan, 0, 0), (0, 0, 0), (0, 0, 0))


# --- inversion ------------------------------------------------------------------------------


@pytest.mark.parametrize("yaw", [0.0, math.pi / 2, 0.7])
def test_inversion_reproduces_a_des_to_first_order_on_the_exact_plant(yaw: float) -> None:
    for mag in (0.2, 0.05):
        for a in small_accelerations(mag):
            att = invert_small_angle(a, yaw, MASS, G)
            # the neglected terms are second order in a (e.g. a_z a_x / g, from T ≈ m g in the
            # horizontal terms), so the relative error is of order |a|/g (2 % at 0.2 m/s²)
            assert relative_error(att, yaw, a) < 1.5 * mag / G, (yaw, a)


def test_inversion_error_is_second_order() -> None:
    a = np.array([1.0, -0.6, 0.3])
    errs = [relative_error(invert_small_angle(a * s, 0.7, MASS, G), 0.7, a * s) for s in (1, 0.1)]
    assert errs[1] < 0.15 * errs[0]  # relative error shrinks ~linearly with |a|


@pytest.mark.parametrize("yaw", [math.pi / 2, 0.7, -1.2, 2.5])
def test_printed_thesis_roll_formula_fails_the_plant_check_at_nonzero_yaw(yaw: float) -> None:
    # printed − corrected roll = (cψ − sψ)(a_x + a_y)/g: worst along a ∝ (1, 1); it vanishes at
    # ψ = π/4 (+kπ), so at ψ = 0.7 (close to π/4) the printed formula is only mildly wrong.
    a = np.array([0.1, 0.1, 0.0])
    ours = relative_error(invert_small_angle(a, yaw, MASS, G), yaw, a)
    printed = relative_error(printed_thesis_inversion(a, yaw), yaw, a)
    assert ours < 0.01
    assert printed > 10 * ours
    if abs(math.cos(yaw) - math.sin(yaw)) > 0.9:
        assert printed > 0.5


def test_printed_thesis_roll_formula_is_wrong_even_at_zero_yaw() -> None:
    # At ψ = 0 the printed formula gives φ = a_x/g (roll answering an x demand); the
    # derivation gives φ = −a_y/g. They coincide only for special a (a_x = −a_y).
    a = np.array([0.2, 0.1, 0.0])
    assert relative_error(printed_thesis_inversion(a, 0.0), 0.0, a) > 0.5
    assert relative_error(invert_small_angle(a, 0.0, MASS, G), 0.0, a) < 0.02
    special = np.array([0.1, -0.1, 0.0])
    assert printed_thesis_inversion(special, 0.0).roll == pytest.approx(
        invert_small_angle(special, 0.0, MASS, G).roll
    )


def test_inversion_signs_at_zero_yaw() -> None:
    fwd = invert_small_angle((1.0, 0.0, 0.0), 0.0, MASS)
    left = invert_small_angle((0.0, 1.0, 0.0), 0.0, MASS)
    assert fwd.pitch > 0 and fwd.roll == 0  # pitch up tilts thrust to +x
    assert left.roll < 0 and left.pitch == 0  # +roll tilts thrust to −y (FLU, z up)
    assert invert_small_angle((0, 0, 0), 1.0, MASS).thrust_n == pytest.approx(MASS * G)
    assert invert_small_angle((0, 0, 1.0), 1.0, MASS).thrust_n == pytest.approx(MASS * (G + 1))


def test_closed_loop_on_exact_point_mass_converges_at_any_yaw() -> None:
    """PD + inversion on the nonlinear translation model with perfect attitude tracking."""
    ctrl = HighLevelController(make_params(gains=PDGains.uniform(kp=1.0, kd=1.6)))
    for yaw in (0.0, 0.7, math.pi / 2, -2.5):
        p, v = np.zeros(3), np.zeros(3)
        sp = np.array([1.0, -1.0, 0.5])
        dt = 0.01
        for _ in range(2000):  # 20 s
            out = ctrl.compute(p, v, yaw, sp, yaw_sp=yaw)
            a = exact_acceleration(out.roll, out.pitch, yaw, out.thrust_n)
            v = v + a * dt
            p = p + v * dt
        assert np.linalg.norm(p - sp) < 0.01, yaw


# --- limits ---------------------------------------------------------------------------------


def test_limits_clip_roll_pitch_and_thrust_and_raise_flags() -> None:
    lim = Limits.from_degrees(20, 10, thrust_min_n=1.0, thrust_max_n=10.0)
    cmd, sat = apply_limits(AttitudeThrust(roll=0.5, pitch=-0.5, thrust_n=12.0), lim)
    assert cmd.roll == pytest.approx(math.radians(20))
    assert cmd.pitch == pytest.approx(-math.radians(10))
    assert cmd.thrust_n == 10.0
    assert sat.roll and sat.pitch and sat.thrust_high and not sat.thrust_low and sat.any
    cmd, sat = apply_limits(AttitudeThrust(0.1, 0.1, 0.2), lim)
    assert (cmd.roll, cmd.pitch, cmd.thrust_n) == (0.1, 0.1, 1.0)
    assert sat.thrust_low and not (sat.roll or sat.pitch or sat.thrust_high)


def test_unsaturated_command_passes_unchanged() -> None:
    cmd = AttitudeThrust(0.1, -0.2, 5.0)
    out, sat = apply_limits(cmd, Limits())
    assert out == cmd and not sat.any


def test_thrust_map_full_thrust_caps_limits() -> None:
    out, sat = apply_limits(AttitudeThrust(0, 0, 50.0), Limits(), thrust_max_n=15.0)
    assert out.thrust_n == 15.0 and sat.thrust_high


def test_bad_limits_are_rejected() -> None:
    with pytest.raises(ControlError):
        Limits(max_roll_rad=-0.1)
    with pytest.raises(ControlError):
        Limits(thrust_min_n=5.0, thrust_max_n=1.0)


# --- thrust map -----------------------------------------------------------------------------


def test_tuned_for_hover_maps_hover_thrust_to_hover_pulse() -> None:
    tm = ThrustMap.tuned_for_hover(MASS, 1500.0)
    assert tm.pulse_from_thrust(MASS * G) == pytest.approx(1500.0, abs=1e-9)
    # u_hover = 400/900, T_full = m g / u²
    assert tm.thrust_full_n == pytest.approx(MASS * G / (400 / 900) ** 2)


def test_thrust_map_round_trip_and_end_points() -> None:
    tm = ThrustMap(pulse_min_us=1100, pulse_max_us=2000, thrust_full_n=16.0)
    assert tm.pulse_from_thrust(0.0) == 1100.0
    assert tm.pulse_from_thrust(16.0) == 2000.0
    assert tm.pulse_from_thrust(4.0) == pytest.approx(1550.0)  # √(1/4) = half way
    for t in np.linspace(0, 16, 33):
        assert tm.thrust_from_pulse(tm.pulse_from_thrust(float(t))) == pytest.approx(t, abs=1e-9)
    for p in np.linspace(1100, 2000, 31):
        assert tm.pulse_from_thrust(tm.thrust_from_pulse(float(p))) == pytest.approx(p)
    assert tm.pulse_from_thrust(-3.0) == 1100.0 and tm.pulse_from_thrust(99.0) == 2000.0
    assert tm.thrust_from_pulse(900.0) == 0.0 and tm.thrust_from_pulse(2200.0) == 16.0


def test_thrust_map_rejects_hover_pulse_outside_range() -> None:
    with pytest.raises(ControlError):
        ThrustMap.tuned_for_hover(MASS, 2100.0)


# --- frames ---------------------------------------------------------------------------------


def test_body_to_imu_flips_pitch_and_yaw() -> None:
    assert body_to_imu(0.1, 0.2, 0.3) == (0.1, -0.2, -0.3)
    assert imu_to_body(*body_to_imu(0.1, 0.2, 0.3)) == (0.1, 0.2, 0.3)


def test_wrap_angle() -> None:
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(0.3) == pytest.approx(0.3)


# --- composed controller --------------------------------------------------------------------


def test_at_set_point_with_unit_z_gain_the_controller_commands_the_hover_pulse() -> None:
    ctrl = HighLevelController(make_params())
    out = ctrl.compute((1, 2, 1.5), (0, 0, 0), 0.4, (1, 2, 1.5), yaw_sp=0.4)
    assert out.roll == 0 and out.pitch == 0
    assert out.thrust_n == pytest.approx(MASS * G)
    assert out.thrust_us == pytest.approx(HOVER_PULSE)
    assert not out.saturation.any


def test_large_error_saturates_and_flags() -> None:
    ctrl = HighLevelController(make_params(limits=Limits(thrust_max_n=8.0)))
    out = ctrl.compute((0, 0, 0), (0, 0, 0), 0.0, (10.0, 0.0, 10.0))
    assert out.pitch == pytest.approx(math.radians(20)) and out.saturation.pitch
    assert out.thrust_n == 8.0 and out.saturation.thrust_high
    assert out.unlimited.pitch == pytest.approx(10.0 / G)


def test_to_setpoint_is_imu_frame() -> None:
    ctrl = HighLevelController(make_params())
    out = ctrl.compute((0, 0, 0), (0, 0, 0), 0.5, (0.1, 0.05, 0.0), yaw_sp=0.6)
    sp = ctrl.to_setpoint(out, yaw_sp=0.6, yaw_meas=0.5, seq=7)
    assert isinstance(sp, Setpoint)
    assert sp.roll == out.roll and sp.pitch == -out.pitch
    assert sp.yaw == pytest.approx(-0.6) and sp.yaw_mocap == pytest.approx(-0.5)
    assert sp.thrust_us == out.thrust_us and sp.seq == 7
    assert ctrl.to_setpoint(out) == Setpoint(sp.roll, sp.pitch, sp.yaw, sp.thrust_us,
                                             sp.yaw_mocap, 0)  # fmt: skip


def test_tilt_compensation_raises_thrust_by_one_over_cos_tilt() -> None:
    ctrl = HighLevelController(make_params(tilt_compensation=True))
    out = ctrl.compute((0, 0, 0), (0, 0, 0), 0.0, (0.5, 0.0, 0.0))
    assert out.thrust_n == pytest.approx(MASS * G / math.cos(out.pitch))
    # on the exact plant, vertical acceleration is then zero
    assert exact_acceleration(out.roll, out.pitch, 0.0, out.thrust_n)[2] == pytest.approx(0.0)


# --- properties -----------------------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)
vec = st.tuples(finite, finite, finite)
gain = st.floats(min_value=0.0, max_value=1e6)
gains3 = st.tuples(gain, gain, gain)


@settings(max_examples=300, deadline=None)
@given(
    pos=vec, vel=vec, pos_sp=vec, vel_sp=vec, acc_ff=vec, yaw=finite, yaw_sp=finite,
    kp=gains3, kd=gains3, tilt=st.floats(0.01, math.pi / 2), comp=st.booleans(),
)  # fmt: skip
def test_outputs_are_finite_and_within_limits_for_any_finite_input(
    pos: tuple[float, float, float],
    vel: tuple[float, float, float],
    pos_sp: tuple[float, float, float],
    vel_sp: tuple[float, float, float],
    acc_ff: tuple[float, float, float],
    yaw: float,
    yaw_sp: float,
    kp: tuple[float, float, float],
    kd: tuple[float, float, float],
    tilt: float,
    comp: bool,
) -> None:
    lim = Limits(max_roll_rad=tilt, max_pitch_rad=tilt, thrust_min_n=0.5, thrust_max_n=12.0)
    params = make_params(gains=PDGains(kp=kp, kd=kd), limits=lim, tilt_compensation=comp)
    ctrl = HighLevelController(params)
    out = ctrl.compute(pos, vel, yaw, pos_sp, vel_sp, yaw_sp, acc_ff)
    values = [*out.a_des, out.roll, out.pitch, out.thrust_n, out.thrust_us]
    assert all(math.isfinite(v) for v in values)
    assert abs(out.roll) <= tilt and abs(out.pitch) <= tilt
    assert 0.5 <= out.thrust_n <= min(12.0, params.thrust_map.thrust_full_n)
    assert 1100.0 <= out.thrust_us <= 2000.0
    sp = ctrl.to_setpoint(out)
    assert all(math.isfinite(v) for v in (sp.roll, sp.pitch, sp.yaw, sp.yaw_mocap, sp.thrust_us))
    assert -math.pi <= sp.yaw < math.pi and -math.pi <= sp.yaw_mocap < math.pi


def test_control_package_imports_no_io_and_no_firmware_emu() -> None:
    import ast
    import pathlib

    import groundstation.control as pkg

    forbidden = {"time", "serial", "socket", "threading", "os", "io", "asyncio", "firmware_emu"}
    for path in pathlib.Path(pkg.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                assert n.split(".")[0] not in forbidden, f"{path.name} imports {n}"
