"""The coupling pair's data: the shipped file equals what the emulator's models give, it
round-trips, and bad files or options are refused with a clear message."""

from __future__ import annotations

import json
from dataclasses import asdict

import pytest

from firmware_emu.physics.vehicles import HORC250
from firmware_emu.scenarios.coupling import static_coupling
from firmware_emu.sim.coupling import joint_params, pair_data
from groundstation.scenarios.errors import PairError
from groundstation.scenarios.pair import PairConfig, PairData
from groundstation.station.config import HORC250 as GS_HORC250


def _model() -> PairData:
    cs = static_coupling().coupling
    assert cs is not None
    return pair_data(HORC250, HORC250, cs)


def test_shipped_pair_file_matches_the_models() -> None:
    shipped, model = PairData.load(), _model()
    a, b = asdict(shipped), asdict(model)
    for key in a:
        if key == "source":
            continue
        if key == "downwash_factor":
            for ra, rb in zip(a[key], b[key], strict=True):
                assert ra == pytest.approx(rb, rel=1e-12, abs=1e-12)
            continue
        assert a[key] == pytest.approx(b[key], rel=1e-12, abs=1e-12), key
    # the assembly (50 g each, THESIS-NOTES §7) makes each vehicle heavier, the stack 2×
    assert shipped.upper_mass_kg == pytest.approx(0.570)
    assert shipped.stack_mass_kg == pytest.approx(2 * shipped.upper_mass_kg)
    assert shipped.upper_hover_pulse_us > GS_HORC250.hover_pulse_us
    # the lower in the wake needs more than a lone vehicle twice as heavy would: η < 1 under it
    assert shipped.stack_hover_pulse_us > shipped.upper_hover_pulse_us
    assert 0.3 < shipped.downwash().at(0.15, 0.0) < 0.9


def test_joint_params_of_the_pair_are_the_lockstep_ones() -> None:
    cs = static_coupling().coupling
    assert cs is not None
    pc = PairConfig("chaser", "target", PairData.load())
    lock, live = joint_params(HORC250, HORC250, cs), pc.joint()
    assert live.mass_kg == pytest.approx(lock.mass_kg, rel=1e-12)
    for pulse in (1300.0, 1722.0, 1900.0):
        t = lock.thrust_map.thrust_from_pulse(pulse)
        assert live.thrust_map.thrust_from_pulse(pulse) == pytest.approx(t, rel=1e-9)


def test_pair_data_round_trips_through_json() -> None:
    d = _model()
    assert PairData.from_dict(json.loads(d.to_json())) == d


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"stack_mass_kg": -1.0}, "stack_mass_kg must be a number > 0"),
        ({"upper_hover_pulse_us": 2500.0}, "outside the ESC range"),
        ({"downwash_factor": [[1.0]]}, "downwash table"),
        ({"linkage_offset_m": "far"}, "linkage_offset_m"),
    ],
)
def test_bad_pair_data_is_refused(change: dict[str, object], words: str, tmp_path) -> None:
    d = json.loads(_model().to_json())
    d.update(change)
    path = tmp_path / "pair.json"
    path.write_text(json.dumps(d))
    with pytest.raises(PairError, match=words):
        PairData.load(path)


def test_missing_and_broken_pair_files_are_refused(tmp_path) -> None:
    d = json.loads(_model().to_json())
    del d["stack_hover_pulse_us"]
    (tmp_path / "a.json").write_text(json.dumps(d))
    with pytest.raises(PairError, match="stack_hover_pulse_us"):
        PairData.load(tmp_path / "a.json")
    (tmp_path / "b.json").write_text("{not json")
    with pytest.raises(PairError, match=r"b\.json"):
        PairData.load(tmp_path / "b.json")
    with pytest.raises(PairError, match=r"nope\.json"):
        PairData.load(tmp_path / "nope.json")


@pytest.mark.parametrize("text", ["quad1", "quad1:quad1", ":quad2", "a:b:c"])
def test_bad_pair_option_is_refused(text: str) -> None:
    with pytest.raises(PairError, match="UPPER:LOWER"):
        PairConfig.parse(text)


def test_pair_vehicle_configs_carry_the_assembly() -> None:
    pc = PairConfig.parse("quad1:quad2")
    up = pc.vehicle_config(GS_HORC250.renamed("quad1"))
    other = GS_HORC250.renamed("quad3")
    assert up.mass_kg == pytest.approx(pc.data.upper_mass_kg)
    assert up.hover_pulse_us == pytest.approx(pc.data.upper_hover_pulse_us)
    assert pc.vehicle_config(other) == other
    assert pc.station_config(GS_HORC250.renamed("quad2")).downwash is not None
