"""atheris target: the ground station's telemetry parser (groundstation/protocol).

Input: link bytes as the station's port delivers them. The ground decoder (`V2Decoder`,
`ground_decoder()`) takes them in chunks (sizes from the first byte) with an idle flush at
the end, and must never raise: feeding "never fails" (parser.py). Each decoded message is
encoded again (`v2.encode`) and must decode to itself. The strict one-frame decoders,
`decode_frame` (v2) and `v1.decode_setpoint`, may raise `ProtocolError` only; so may the
v1 decoder's feed, which must not raise at all.

    .venv/bin/python fuzzing/fuzz_telemetry.py [libFuzzer flags] [corpus dirs]
"""

from __future__ import annotations

import contextlib
import sys

import atheris

with atheris.instrument_imports():
    from groundstation.protocol import ProtocolError
    from groundstation.protocol import v1 as proto_v1
    from groundstation.protocol import v2 as proto_v2
    from groundstation.protocol.parser import decode_frame, ground_decoder


def check(data: bytes) -> None:
    step = 1 + (data[0] % 64) if data else 1
    dec = ground_decoder()
    msgs = []
    for i in range(0, len(data), step):
        msgs += dec.feed(data[i : i + step])
    msgs += dec.flush()
    assert dec.pending == 0, dec.pending
    for m in msgs:
        frame = proto_v2.encode(m)
        again = decode_frame(frame)
        assert again == m, (m, again)
    with contextlib.suppress(ProtocolError):
        decode_frame(data)
    with contextlib.suppress(ProtocolError):
        proto_v1.decode_setpoint(data[:9])
    proto_v1.V1Decoder().feed(data)


def main() -> None:
    atheris.Setup(sys.argv, check)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
