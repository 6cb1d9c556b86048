"""atheris target: pair-data JSON (groundstation/scenarios/pair.py, `PairData.load`).

Input, by its first byte: even, the rest is the bytes of a pair file (seed: the shipped
horc250_pair.json); odd, the rest drives a structured mutation of the shipped file's fields
(each kept, dropped, or replaced by a hostile JSON value: NaN, infinities, huge and negative
numbers, strings, booleans, null, empty, ragged and nested lists, objects), which byte-level
mutation of a 4 kB file seldom reaches. `PairData.load` reads the file as `--pair-data FILE`
does; a file that loads must give a downwash map that evaluates (the lower's feed-forward in
flight) and survive `to_json` and loading that back. Anything raised but `PairError` (the
documented error) is a finding.

    .venv/bin/python fuzzing/fuzz_pair_json.py [libFuzzer flags] [corpus dirs]
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import tempfile
from typing import Any

import atheris

with atheris.instrument_imports():
    from groundstation.scenarios.errors import PairError
    from groundstation.scenarios.pair import PairData

_DIR = tempfile.mkdtemp(prefix="ql-fuzz-pair-")
_TMP = os.path.join(_DIR, "pair.json")
_BACK = os.path.join(_DIR, "back.json")
_SHIPPED: dict[str, Any] = json.loads(PairData.load().to_json())


def _hostile(fdp: atheris.FuzzedDataProvider, like: Any) -> Any:
    k = fdp.ConsumeIntInRange(0, 13)
    if k == 0:
        return fdp.ConsumeFloat()  # any double, NaN and infinities included
    if k == 1:
        return fdp.ConsumeInt(8)
    if k == 2:
        return fdp.ConsumeUnicodeNoSurrogates(8)
    if k == 3:
        return fdp.ConsumeBool()
    if k == 4:
        return None
    if k == 5:
        return []
    if k == 6:
        return {}
    if k == 7:
        return [fdp.ConsumeFloat() for _ in range(fdp.ConsumeIntInRange(0, 4))]
    if k == 8:
        return [
            [fdp.ConsumeFloat()] * fdp.ConsumeIntInRange(0, 3)
            for _ in range(fdp.ConsumeIntInRange(0, 3))
        ]
    if k == 9 and isinstance(like, list):
        return like[: fdp.ConsumeIntInRange(0, len(like))]  # shortened: ragged or empty table
    if k == 10 and isinstance(like, list):
        return [_hostile(fdp, x) for x in like]
    if k == 11:
        return [like]
    if k == 12 and isinstance(like, int | float) and not isinstance(like, bool):
        return -like
    return like


def _structured(fdp: atheris.FuzzedDataProvider) -> bytes:
    d: dict[str, Any] = {}
    for key, value in _SHIPPED.items():
        action = fdp.ConsumeIntInRange(0, 5)
        if action == 0:
            continue  # dropped
        d[key] = _hostile(fdp, value) if action == 1 else value
    if fdp.ConsumeBool():
        d[fdp.ConsumeUnicodeNoSurrogates(6)] = _hostile(fdp, 0.0)
    return json.dumps(d).encode()


def check(data: bytes) -> None:
    structured = bool(data) and data[0] & 1
    body = _structured(atheris.FuzzedDataProvider(data[1:])) if structured else data[1:]
    with open(_TMP, "wb") as f:
        f.write(body)
    try:
        pair = PairData.load(_TMP)
    except PairError:
        return
    dw = pair.downwash()
    for dz in (*pair.downwash_dz_m[:2], 0.3, 1.0):
        for lateral in (*pair.downwash_lateral_m[:2], 0.0, 0.2):
            if math.isfinite(dz) and math.isfinite(lateral):
                dw.at(dz, lateral)
    with open(_BACK, "w") as f:
        f.write(pair.to_json())
    with contextlib.suppress(PairError):
        PairData.load(_BACK)


def main() -> None:
    atheris.Setup(sys.argv, check)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
