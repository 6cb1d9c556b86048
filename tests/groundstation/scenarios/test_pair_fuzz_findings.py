"""Pair files that atheris found to crash the loader or the flight after it
(fuzzing/fuzz_pair_json.py); each must now be a PairError before anything flies
(tests/fuzzing/regressions/pair_json/)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from groundstation.scenarios.errors import PairError
from groundstation.scenarios.pair import PairData


def _shipped() -> dict[str, Any]:
    return json.loads(PairData.load().to_json())


def _write(tmp_path: Path, d: dict[str, Any]) -> Path:
    f = tmp_path / "pair.json"
    f.write_text(json.dumps(d))
    return f


def test_a_file_that_is_not_utf8_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "pair.json"
    f.write_bytes(b'{"upper_mass_kg": \xc0}')
    with pytest.raises(
        PairError, match=r"pair file .*pair.json: 'utf-8' codec"
    ):  # was UnicodeDecodeError
        PairData.load(f)


def test_a_table_entry_that_is_not_a_number_is_refused(tmp_path: Path) -> None:
    d = _shipped()
    d["downwash_dz_m"][0] = "x"
    with pytest.raises(
        PairError, match=r"could not convert string to float: 'x'"
    ):  # was ValueError
        PairData.load(_write(tmp_path, d))


@pytest.mark.parametrize("axis", ["downwash_dz_m", "downwash_lateral_m"])
def test_an_empty_downwash_table_is_refused(tmp_path: Path, axis: str) -> None:
    # was: loaded, then IndexError in DownwashMap.at() in flight (the lower's feed-forward)
    d = _shipped()
    d[axis] = []
    d["downwash_factor"] = [] if axis == "downwash_dz_m" else [[] for _ in d["downwash_factor"]]
    with pytest.raises(PairError, match=r"downwash table is empty"):
        PairData.load(_write(tmp_path, d))


def test_a_nan_in_the_downwash_table_is_refused(tmp_path: Path) -> None:
    d = _shipped()
    d["downwash_factor"][1][1] = float("nan")  # json.dumps writes NaN, json.loads reads it
    with pytest.raises(PairError, match=r"NaN or infinite"):
        PairData.load(_write(tmp_path, d))


def test_the_shipped_pair_still_loads() -> None:
    p = PairData.load()
    assert p.downwash().at(p.downwash_dz_m[0], 0.0) > 0.0
