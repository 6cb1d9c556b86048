"""The world's coupling fast paths, pinned bit for bit to the expressions they replaced:
`CoupledPair.member_state` (Python floats, ``A.dot``, the angles inlined), `CoupledPair.pulses`
(the owner order once), `StackWake` (the stack's fixed wake geometry once), `coupled_wake_factors`
and `pair_wake_factors` (Python floats, ``A.dot``), `merge_wake_factors` (a left-to-right sum),
`magnet_wrench` and `face_gap` (``A.dot``, the norm as np.linalg.norm computes it)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emu.coupling.body import couple_bodies, with_assembly
from firmware_emu.coupling.mechanics import (
    ZERO_WRENCH,
    CoupledPair,
    CouplingConfig,
    face_gap,
    magnet_wrench,
)
from firmware_emu.coupling.plant_wake import coupled_wake_factors, pair_wake_factors
from firmware_emu.coupling.stack_wake import StackWake
from firmware_emu.coupling.wake import (
    WAKE_MERGE_END_M,
    WAKE_MERGE_START_M,
    WAKE_SPREAD_RATE,
    merge_wake_factors,
    wake_thrust_factors,
)
from firmware_emu.physics.dynamics import N_RIGID, Plant
from firmware_emu.physics.rotations import euler_zyx, rot_z, rotation_zyx
from firmware_emu.physics.vehicles import HORC250

W_HOVER = HORC250.hover_omega_rad_s


def _bits(a: object) -> bytes:
    return np.asarray(a, dtype=np.float64).tobytes()


def _pair(yaw_rad: float, lower_active: bool) -> CoupledPair:
    body = couple_bodies(HORC250, HORC250, 0.15, yaw_rad, lower_active)
    params = body.integrator_params()
    y0 = np.zeros(N_RIGID + params.n_rotors)
    plant = Plant(params, y0, dt=1e-3, ground_z=None)
    cfg = CouplingConfig("up", "lo", lower_active=lower_active)
    return CoupledPair(cfg, body, plant, 0.0, y0.copy())


def _random_state(rng: np.random.Generator, n_rotors: int) -> np.ndarray:
    y = np.empty(N_RIGID + n_rotors)
    y[0:3] = rng.normal(0.0, 2.0, 3)
    y[3:6] = rng.normal(0.0, 1.0, 3)
    y[6:8] = rng.normal(0.0, 0.4, 2)
    y[8] = rng.uniform(-math.pi, math.pi)
    y[9:12] = rng.normal(0.0, 2.0, 3)
    y[N_RIGID:] = W_HOVER * rng.uniform(0.0, 1.5, n_rotors)
    return y


def _member_state_reference(pair: CoupledPair, name: str) -> np.ndarray:
    """The member view as the array expression computed it (before the fast path)."""
    m = pair.body.upper if name == pair.config.upper else pair.body.lower
    Rz = rot_z(m.yaw_rad)
    r_arr = np.asarray(m.cg_offset_m)
    rotor_idx = N_RIGID + np.asarray(m.rotor_indices, dtype=np.intp)
    y = pair.plant.state
    R = rotation_zyx(float(y[6]), float(y[7]), float(y[8]))
    w = y[9:12]
    r = m.cg_offset_m
    wxr = np.array(
        [w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0]]
    )
    out = np.zeros(N_RIGID + 4)
    out[0:3] = y[0:3] + R @ r_arr
    out[3:6] = y[3:6] + R @ wxr
    out[6:9] = euler_zyx(R @ Rz)
    out[9:12] = Rz.T @ w
    if m.rotor_indices:
        out[N_RIGID:] = y[rotor_idx]
    return out


@pytest.mark.parametrize(("yaw_rad", "active"), [(0.0, True), (0.7, True), (-2.1, False)])
def test_member_state_equals_the_array_expression_bit_for_bit(yaw_rad: float, active: bool) -> None:
    rng = np.random.default_rng(11)
    pair = _pair(yaw_rad, active)
    for k in range(300):
        pair.plant.state = _random_state(rng, pair.plant.params.n_rotors)
        if k % 7 == 0:  # signed zeros and a level, still body
            pair.plant.state[6:12] = (-0.0, 0.0, -0.0, -0.0, 0.0, -0.0)
        pair.plant.t = 1e-3 * (k + 1)
        for name in ("up", "lo"):
            got = pair.member_state(name)
            assert got.shape == (N_RIGID + 4,) and got.dtype == np.float64
            assert _bits(got) == _bits(_member_state_reference(pair, name)), (k, name)
            assert pair.member_state(name) is got  # one view per member and plant time


def test_matrix_products_as_dot_equal_matmul_bit_for_bit() -> None:
    """``A.dot(B)`` makes the BLAS call ``A @ B`` makes, for every shape and layout used."""
    rng = np.random.default_rng(5)
    for _ in range(2000):
        R = rotation_zyx(*rng.normal(0.0, 1.0, 3))
        M = rng.normal(0.0, 1.0, (4, 3))
        v = rng.normal(0.0, 1.0, 3)
        y = rng.normal(0.0, 1.0, 16)
        Rz = rot_z(float(rng.uniform(-3.0, 3.0)))
        assert _bits(R.dot(v)) == _bits(R @ v)
        assert _bits(R.dot(Rz)) == _bits(R @ Rz)
        assert _bits(Rz.T.dot(y[9:12])) == _bits(Rz.T @ y[9:12])
        assert _bits(R.T.dot(v)) == _bits(R.T @ v)
        assert _bits(M.dot(R.T)) == _bits(M @ R.T)
        assert _bits(M.dot(R)) == _bits(M @ R)


def test_pulses_take_each_owners_pulses_in_rotor_owner_order() -> None:
    for active in (True, False):
        pair = _pair(0.3, active)
        upper, lower = (1101.0, 1102.0, 1103.0, 1104.0), (1201.0, 1202.0, 1203.0, 1204.0)
        by = {"upper": list(upper), "lower": list(lower)}
        want = [by[o].pop(0) for o in pair.body.rotor_owner]
        assert pair.pulses(upper, lower) == want
        assert pair.pulses(upper, lower) == want  # the order, kept, serves again
    assert len(want) == 4 and want == list(upper)  # the passive lower's pulses are dropped


Hubs = list[tuple[float, ...]]


def _geometries(rng: np.random.Generator) -> list[tuple[Hubs, Hubs]]:
    hubs = np.array([r.position_m for r in HORC250.rotors])
    out: list[tuple[Hubs, Hubs]] = []
    for _ in range(60):
        dz = float(rng.uniform(-0.4, 1.2))
        up = hubs + np.array([*rng.normal(0.0, 0.1, 2), dz]) + rng.normal(0.0, 0.01, (4, 3))
        lo = hubs + rng.normal(0.0, 0.01, (4, 3))
        out.append(([tuple(map(float, p)) for p in up], [tuple(map(float, p)) for p in lo]))
    far: Hubs = [(x, y, z - 1e5) for x, y, z in out[0][0]]  # 100 km below: growth ≤ 1e-12
    out.append((far, out[0][1]))
    return out


def test_stack_wake_equals_wake_thrust_factors_bit_for_bit() -> None:
    rng = np.random.default_rng(8)
    kt = HORC250.k_thrust
    t_hover = kt * W_HOVER**2
    lossy = 0
    for g, (up, lo) in enumerate(_geometries(rng)):
        for mixing in (WAKE_SPREAD_RATE, 0.0):
            wake = StackWake(up, lo, kt, mixing_rate=mixing)
            for _ in range(10):
                thrusts = [float(x) for x in t_hover * rng.uniform(-0.2, 1.5, 4)]  # some off
                clean = [float(x) for x in t_hover * rng.uniform(-0.2, 1.5, 4)]
                if g % 5 == 0:
                    thrusts[0] = 5e-324  # the smallest thrust still on
                got = wake.factors(thrusts, clean)
                want = wake_thrust_factors(up, thrusts, lo, clean, kt, mixing_rate=mixing)
                assert _bits(got) == _bits(want), g
                lossy += any(f < 1.0 for f in got)
    assert lossy > 300  # most cases put lower rotors in a slipstream


def test_coupled_wake_factors_equal_the_general_path_bit_for_bit() -> None:
    rng = np.random.default_rng(9)
    for active in (True, False):
        pair = _pair(0.4, active)
        b = pair.body
        rot, kt = b.params.rotors, b.params.k_thrust
        up, lo = list(b.upper.rotor_indices), list(b.lower.rotor_indices)
        for _ in range(200):
            pair.plant.state = _random_state(rng, b.params.n_rotors)
            w = pair.plant.state[N_RIGID:]
            want = np.ones(b.params.n_rotors)
            if lo:
                want[lo] = wake_thrust_factors(
                    [rot[i].position_m for i in up],
                    [float(kt * w[i] ** 2) for i in up],
                    [rot[i].position_m for i in lo],
                    [float(kt * w[i] ** 2) for i in lo],
                    kt,
                )
            assert _bits(coupled_wake_factors(pair)) == _bits(want)


def _pair_wake_reference(upper: Plant, lower: Plant) -> tuple[float, ...] | None:
    """`pair_wake_factors` as the array expression computed it (numpy scalars, ``@``)."""
    yu, yl = upper.state, lower.state
    dz = float(yu[2] - yl[2])
    if dz <= 0.0 or math.hypot(*(yu[0:2] - yl[0:2])) > 1.0:
        return None

    def hubs(y: np.ndarray, p: Plant) -> tuple[np.ndarray, np.ndarray]:
        R = rotation_zyx(float(y[6]), float(y[7]), float(y[8]))
        return y[0:3] + np.array([r.position_m for r in p.params.rotors]) @ R.T, R

    hu, _ = hubs(yu, upper)
    hl, Rl = hubs(yl, lower)
    kt = upper.params.k_thrust
    thrust_u = [
        float(e * kt * w * w) for e, w in zip(upper.thrust_factor, yu[N_RIGID:], strict=True)
    ]
    clean_l = [float(lower.params.k_thrust * w * w) for w in yl[N_RIGID:]]
    up_l = (hu - yl[0:3]) @ Rl
    lo_l = (hl - yl[0:3]) @ Rl
    f = wake_thrust_factors(
        [tuple(p) for p in up_l], thrust_u, [tuple(p) for p in lo_l], clean_l, kt
    )
    return _merge_reference(f, float(np.mean(up_l[:, 2]) - np.mean(lo_l[:, 2])))


def _merge_reference(f: tuple[float, ...] | list[float], separation_m: float) -> tuple[float, ...]:
    start, end = WAKE_MERGE_START_M, WAKE_MERGE_END_M
    w = min(max((separation_m - start) / (end - start), 0.0), 1.0)
    mean = sum(f) / len(f)
    return tuple((1.0 - w) * x + w * mean for x in f)


def test_pair_wake_factors_equal_the_array_expression_bit_for_bit() -> None:
    rng = np.random.default_rng(12)
    flight = with_assembly(HORC250)
    up, lo = Plant(flight, dt=1e-3, ground_z=None), Plant(flight, dt=1e-3, ground_z=None)
    in_wake = 0
    for k in range(400):
        yu, yl = _random_state(rng, 4), _random_state(rng, 4)
        yl[0:3] = yu[0:3] + np.array([*rng.normal(0.0, 0.3, 2), -rng.uniform(-0.2, 1.5)])
        yu[6:8] *= 0.3
        yl[6:8] *= 0.3
        up.state, lo.state = yu, yl
        up.thrust_factor = rng.uniform(0.5, 1.0, 4) if k % 2 else np.ones(4)
        got, want = pair_wake_factors(up, lo), _pair_wake_reference(up, lo)
        assert (got is None) == (want is None), k
        if got is not None:
            assert _bits(got) == _bits(want), k
            in_wake += any(f < 1.0 for f in got)
    assert in_wake > 150


def test_merge_of_floats_equals_the_merge_of_numpy_scalars() -> None:
    """The sum is left to right for both, as sum() adds numpy scalars on every Python."""
    rng = np.random.default_rng(13)
    for _ in range(2000):
        f = rng.uniform(0.2, 1.0, 4)
        sep = float(rng.uniform(0.0, 1.2))
        want = _merge_reference(list(f), sep)  # numpy scalars: PyNumber_Add, not compensated
        assert _bits(merge_wake_factors(f.tolist(), sep)) == _bits(want)
        assert _bits(merge_wake_factors(list(f), sep)) == _bits(want)


def _faces_reference(cfg: CouplingConfig, yu: np.ndarray, yl: np.ndarray) -> tuple[np.ndarray, ...]:
    Ru = rotation_zyx(float(yu[6]), float(yu[7]), float(yu[8]))
    Rl = rotation_zyx(float(yl[6]), float(yl[7]), float(yl[8]))
    h = 0.5 * cfg.offset_m
    fu = yu[0:3] + Ru @ np.array([0.0, 0.0, -h])
    fl = yl[0:3] + Rl @ np.array([0.0, 0.0, h])
    return fu, fl, Ru, Rl, Ru.T @ (fl - fu)


def _magnet_wrench_reference(
    cfg: CouplingConfig, yu: np.ndarray, yl: np.ndarray
) -> tuple[np.ndarray, ...] | None:
    _, _, Ru, Rl, d_u = _faces_reference(cfg, yu, yl)
    dist = float(np.linalg.norm(d_u))
    if d_u[2] > 0.0 or dist > cfg.assembly.range_m or dist < 1e-12:
        return None
    r_m = 0.5 * cfg.assembly.magnet_diameter_m
    n_u = np.array([d_u[0], d_u[1], d_u[2] - r_m])
    f = cfg.assembly.magnet_force(dist) * (Ru @ (n_u / float(np.linalg.norm(n_u))))
    h = 0.5 * cfg.offset_m
    arm_u = np.array([0.0, 0.0, -h]) + 0.5 * d_u
    arm_l = Rl.T @ (Ru @ (np.array([0.0, 0.0, -h]) + 0.5 * d_u) + yu[0:3] - yl[0:3])
    return f, np.cross(arm_u, Ru.T @ f), -f, np.cross(arm_l, Rl.T @ -f)


def test_magnet_wrench_and_face_gap_equal_the_array_expressions_bit_for_bit() -> None:
    rng = np.random.default_rng(14)
    cfg = CouplingConfig("up", "lo")
    pulled = 0
    for k in range(1000):
        yu, yl = _random_state(rng, 4), _random_state(rng, 4)
        yu[6:8] *= 0.2
        yl[6:9] = yu[6:9] + rng.normal(0.0, 0.05, 3)
        Ru = rotation_zyx(*yu[6:9])
        # the lower's face 0-60 mm below the upper's, a few mm off axis
        gap = np.array([*rng.normal(0.0, 0.004, 2), -rng.uniform(-0.005, 0.06)])
        face_l = yu[0:3] + Ru @ np.array([0.0, 0.0, -0.075]) + Ru @ gap
        yl[0:3] = face_l - rotation_zyx(*yl[6:9]) @ np.array([0.0, 0.0, 0.075])
        want = _magnet_wrench_reference(cfg, yu, yl)
        got = magnet_wrench(cfg, yu, yl)
        if want is None:
            assert got is ZERO_WRENCH, k
        else:
            pulled += 1
            assert _bits([got.f_upper, got.m_upper, got.f_lower, got.m_lower]) == _bits(want), k
        d_u = _faces_reference(cfg, yu, yl)[4]
        want_gap = (float(-d_u[2]), float(math.hypot(d_u[0], d_u[1])))
        assert _bits(face_gap(cfg, yu, yl)) == _bits(want_gap), k
    assert pulled > 600
