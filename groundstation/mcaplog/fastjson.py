"""JSON for MCAP messages: orjson when installed, the stdlib `json` otherwise, same values.

`dumps` gives compact UTF-8 JSON of a payload; numpy scalars and arrays become numbers and
lists, sets sorted lists, and non-finite floats (JSON has no NaN/inf) `null`. orjson does all
of this ~20x faster than `json.dumps`; whatever orjson refuses (ints beyond 64 bits, non-str
dict keys, float subclasses, lone surrogates, ...) is handed to the stdlib path, which decides
as before (and raises the same `TypeError` for what it cannot encode either). orjson's text
can differ from the stdlib's in spelling only (`0.00001` for `1e-05`, UTF-8 instead of
`\\u00e9`): both write the shortest repr that round-trips, so every parsed value is identical.

`loads` parses with orjson and falls back to `json.loads` for what orjson rejects (the
`NaN`/`Infinity` literals), so foreign logs still read. One difference remains: an integer
beyond 64 bits (|n| >= 2**64, or < -2**63) comes back from orjson as a float where
`json.loads` gives an int; no quadlink schema carries such integers (log times are in the
MCAP record, payload timestamps are sec/nsec).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

try:
    import orjson as _orjson
except ImportError:  # pragma: no cover (orjson is a dependency; keep working without it)
    _orjson = None  # type: ignore[assignment]

HAVE_ORJSON = _orjson is not None


def _jsonable(obj: Any) -> Any:
    """`default` hook: numpy scalars/arrays and sets to plain JSON; anything else refused."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, set | frozenset):
        return sorted(obj)
    raise TypeError(f"cannot JSON-encode {type(obj).__name__}: convert it to numbers/lists")


def _sanitize(obj: Any) -> Any:
    """Replace non-finite floats (JSON has no NaN/inf) with None, recursively."""
    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.ndarray):
        return _sanitize(obj.tolist())
    if isinstance(obj, Mapping):
        return {k: _sanitize(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_sanitize(v) for v in obj]
    return obj


def dumps_stdlib(payload: Any) -> bytes:
    """The reference encoder (stdlib `json`): compact, numpy converted, NaN/inf as null."""
    try:
        text = json.dumps(payload, separators=(",", ":"), allow_nan=False, default=_jsonable)
    except ValueError:  # a NaN or inf somewhere: take the slow path
        text = json.dumps(_sanitize(payload), separators=(",", ":"), default=_jsonable)
    return text.encode()


if _orjson is not None:
    _OJ_DUMPS = _orjson.dumps
    _OJ_LOADS = _orjson.loads
    _OJ_ENCODE_ERROR = _orjson.JSONEncodeError
    _OJ_DECODE_ERROR = _orjson.JSONDecodeError
    # dataclasses and datetimes go to `_jsonable` (which refuses them, as json.dumps does)
    _OJ_OPTS = _orjson.OPT_PASSTHROUGH_DATACLASS | _orjson.OPT_PASSTHROUGH_DATETIME

    def dumps(payload: Any) -> bytes:
        """Compact JSON bytes of `payload` (see the module doc)."""
        try:
            return _OJ_DUMPS(payload, default=_jsonable, option=_OJ_OPTS)
        except _OJ_ENCODE_ERROR:
            return dumps_stdlib(payload)

    def loads(data: bytes | bytearray | memoryview | str) -> Any:
        """Parse one JSON document."""
        try:
            return _OJ_LOADS(data)
        except _OJ_DECODE_ERROR:
            return json.loads(bytes(data) if isinstance(data, memoryview) else data)

else:  # pragma: no cover
    dumps = dumps_stdlib

    def loads(data: bytes | bytearray | memoryview | str) -> Any:
        """Parse one JSON document."""
        return json.loads(bytes(data) if isinstance(data, memoryview) else data)
