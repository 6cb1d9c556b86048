"""`--radio-key NAME=KEYFILE` (groundstation and firmware-emu serve): `keys.vehicle_keys`."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from groundstation.keys import KeyFileError, new_key, vehicle_keys


def test_each_vehicle_gets_its_loaded_key(tmp_path: Path) -> None:
    p1, k1 = new_key("quad1", tmp_path)
    p2, _ = new_key("quad2", tmp_path)
    got = vehicle_keys([f"quad1={p1}", f"quad2={p2}"], ["quad1", "quad2"])
    assert set(got) == {"quad1", "quad2"}
    assert got["quad1"].secret == k1.secret


@pytest.mark.parametrize(
    ("spec", "why"),
    [
        ("quad1", "give NAME=KEYFILE"),
        ("=x.key", "give NAME=KEYFILE"),
        ("quad9={p}", "no vehicle 'quad9'"),
        ("quad1={tmp}/nope.key", "--radio-key quad1:"),
    ],
)
def test_bad_options_are_refused_with_the_reason(tmp_path: Path, spec: str, why: str) -> None:
    p, _ = new_key("quad1", tmp_path)
    with pytest.raises(KeyFileError, match=why):
        vehicle_keys([spec.format(p=p, tmp=tmp_path)], ["quad1"])


def test_twice_and_loose_permissions_are_refused(tmp_path: Path) -> None:
    p, _ = new_key("quad1", tmp_path)
    with pytest.raises(KeyFileError, match="given twice"):
        vehicle_keys([f"quad1={p}", f"quad1={p}"], ["quad1"])
    os.chmod(p, 0o644)
    with pytest.raises(KeyFileError, match="chmod 600"):
        vehicle_keys([f"quad1={p}"], ["quad1"])
