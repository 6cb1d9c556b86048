"""`World`'s fast paths, pinned to the expressions they replaced: the magnet pair's reach test
in Python floats (`world._beyond`, exact test in a band around the reach), and the coupled
plant's unpushed external force (the shared zero array)."""

from __future__ import annotations

import math

import numpy as np

from firmware_emu.coupling.mechanics import CouplingConfig
from firmware_emu.physics.imu import ImuParams
from firmware_emu.physics.vehicles import HORC250
from firmware_emu.sim.world import World, WorldConfig, _beyond
from tests.firmware_emu.coupling.test_coupling_world import free_fall_pair, run_to_contact


def _pair_world() -> World:
    w = World(WorldConfig(ground_z=None), np.random.default_rng(0), CouplingConfig("up", "lo"))
    for name in ("up", "lo"):
        w.add_vehicle(name, HORC250, imu_params=ImuParams.ideal())
    return w


def test_magnet_pair_reach_test_equals_the_norm_expression() -> None:
    w = _pair_world()
    c = w.coupling
    assert c is not None
    reach = c.offset_m + 2.0 * c.assembly.range_m + 0.05
    rng = np.random.default_rng(21)
    yu, yl = w.vehicles["up"].plant.state, w.vehicles["lo"].plant.state
    decided = undecided = 0
    for k in range(20000):
        # |d| = reach (1 + eps), eps from 1e-17 to 1, either side, in any direction
        eps = (1.0 if k % 2 else -1.0) * 10.0 ** rng.uniform(-17.0, 0.0)
        u = rng.normal(0.0, 1.0, 3)
        yu[0:3] = rng.normal(0.0, 3.0, 3)
        yl[0:3] = yu[0:3] - reach * (1.0 + eps) * u / float(np.linalg.norm(u))
        d = yu[0:3] - yl[0:3]
        far = math.sqrt(d.dot(d)) > reach  # the expression the fast path replaced
        assert w._magnet_pair() == (() if far else ("up", "lo")), k
        fast = _beyond(yu[0:3].tolist(), yl[0:3].tolist(), reach)
        if fast is None:
            undecided += 1
        else:
            assert fast == far, k
            decided += 1
    assert decided > 9000 and undecided > 6000  # both paths taken (band: |eps| < 5e-10)


def test_beyond_leaves_a_nan_to_the_exact_test() -> None:
    assert _beyond([math.nan, 0.0, 0.0], [0.0, 0.0, 0.0], 0.3) is None
    assert _beyond([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.3) is True
    assert _beyond([0.1, 0.0, 0.0], [0.0, 0.0, 0.0], 0.3) is False


def test_coupled_plant_gets_the_members_pushes_and_zero_otherwise() -> None:
    w = free_fall_pair(gap=0.01, closing=0.2)
    run_to_contact(w)
    assert w.pair is not None
    w.step()
    f = w.pair.plant.f_ext
    assert f.tobytes() == np.zeros(3).tobytes()  # +0.0, as zeros + zeros made it
    w.push("upper", w.t, 1.0, np.array([1.0, -2.0, 0.5]))
    w.push("lower", w.t, 1.0, np.array([0.25, 0.0, -0.0]))
    w.step()
    want = np.zeros(3) + np.array([1.0, -2.0, 0.5]) + (np.zeros(3) + np.array([0.25, 0.0, -0.0]))
    assert w.pair.plant.f_ext.tobytes() == want.tobytes()
