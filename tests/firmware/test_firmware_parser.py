"""Differential: the C core's v1/v2 stream decoders against groundstation.protocol's.

Every stream the protocol fuzzers produce (tests/support/corruption.py: their message
mixes, their eleven corruption classes, garbage, duplicated and reordered frames), cut into
random chunks with idle-gap flushes, plus sync-rich byte soup, goes to both decoders; after
every chunk the decoded messages, all counters and the pending byte counts must be
identical. More than 10^4 streams per run (the issue's floor), per direction and protocol.
"""

from __future__ import annotations

import fwdiff
import numpy as np
import pytest
import qlcore
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.protocol import v1, v2
from groundstation.protocol.crc import CRC_CHECK, crc16
from groundstation.protocol.messages import Setpoint
from groundstation.protocol.parser import (
    GROUND_RECEIVES,
    VEHICLE_RECEIVES,
    V2Decoder,
    ground_decoder,
    vehicle_decoder,
)
from tests.support import corruption as fuzz

N_STREAMS = 10_000  # per direction / protocol, per run


def _v2_streams(messages: list[object], seed: int, n: int) -> list[fwdiff.Stream]:
    frames, _ = fuzz.v2_frames(messages)
    return list(fwdiff.fuzz_streams(frames, fuzz.corrupt, len(fuzz.CLASSES), seed))[:n]


def _run(py: object, cc: object, streams: list[fwdiff.Stream]) -> int:
    return sum(fwdiff.compare_parsers(py, cc, s) for s in streams)


@pytest.mark.slow  # 10^4 streams
def test_v2_uplink_streams_decode_identically_on_the_vehicle() -> None:
    streams = _v2_streams(
        fuzz.uplink_messages(np.random.default_rng(101), 2 * N_STREAMS), 102, N_STREAMS
    )
    py, cc = vehicle_decoder(), qlcore.CoreV2Decoder(VEHICLE_RECEIVES)
    msgs = _run(py, cc, streams)
    assert len(streams) >= 10_000
    assert msgs >= N_STREAMS  # the intact frames came through (both sides, identically)
    c = py.counters
    assert c.bad_crc and c.bad_length and c.oversize and c.truncated and c.unexpected_id == 0


@pytest.mark.slow  # 10^4 streams
def test_v2_downlink_streams_decode_identically_on_the_ground() -> None:
    streams = _v2_streams(
        fuzz.downlink_messages(np.random.default_rng(201), 2 * N_STREAMS), 202, N_STREAMS
    )
    py, cc = ground_decoder(), qlcore.CoreV2Decoder(GROUND_RECEIVES)
    assert _run(py, cc, streams) >= N_STREAMS
    assert len(streams) >= 10_000


def test_vehicle_decoder_on_downlink_traffic_counts_the_same_unexpected_ids() -> None:
    # the vehicle hearing the other side's frames: intact but unwanted, consumed, not re-scanned
    streams = _v2_streams(fuzz.downlink_messages(np.random.default_rng(301), 4000), 302, 2000)
    py, cc = vehicle_decoder(), qlcore.CoreV2Decoder(VEHICLE_RECEIVES)
    _run(py, cc, streams)
    assert py.counters.unexpected_id > 500


@pytest.mark.slow  # 10^4 streams
def test_v1_streams_decode_identically() -> None:
    frames, _ = fuzz.v1_frames(fuzz.setpoints(np.random.default_rng(401), 2 * N_STREAMS, 20.0))
    streams = list(fwdiff.fuzz_streams(frames, fuzz.corrupt, len(fuzz.CLASSES), 402))
    py, cc = v1.V1Decoder(), qlcore.CoreV1Decoder()
    assert _run(py, cc, streams) >= N_STREAMS
    assert len(streams) >= 10_000
    assert py.counters.implausible > 0  # the ambiguous end byte was exercised


@pytest.mark.slow  # 5000 streams
def test_sync_rich_byte_soup_decodes_identically() -> None:
    frames, _ = fuzz.v2_frames(fuzz.uplink_messages(np.random.default_rng(501), 400))
    frames += fuzz.v2_frames(fuzz.downlink_messages(np.random.default_rng(502), 100))[0]
    streams = list(fwdiff.noise_streams(frames, 5000, 503))
    for accept in (None, VEHICLE_RECEIVES):
        py = V2Decoder(accept)
        cc = qlcore.CoreV2Decoder(accept)
        _run(py, cc, streams)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.binary(max_size=80), min_size=1, max_size=6), st.lists(st.booleans(), max_size=6)
)
def test_arbitrary_bytes_decode_identically(chunks: list[bytes], idle: list[bool]) -> None:
    flags = [i < len(idle) and idle[i] for i in range(len(chunks))]
    fwdiff.compare_parsers(V2Decoder(), qlcore.CoreV2Decoder(), fwdiff.Stream(chunks, flags))
    fwdiff.compare_parsers(v1.V1Decoder(), qlcore.CoreV1Decoder(), fwdiff.Stream(chunks, flags))


# ----------------------------------------------------------------------------- the detector works
def test_a_byte_flipped_in_the_c_sides_stream_only_is_caught() -> None:
    """Deliberate disagreement (in the fixture, not the sources): one bit of one intact frame,
    fed to the C decoder only. The differential comparison must flag it."""
    frames, _ = fuzz.v2_frames(fuzz.uplink_messages(np.random.default_rng(601), 40))
    stream = fwdiff.Stream([b"".join(frames[:10]), b"".join(frames[10:20])], [False, True])
    fwdiff.compare_parsers(
        vehicle_decoder(), qlcore.CoreV2Decoder(VEHICLE_RECEIVES), stream
    )  # agrees
    flipped = stream.with_flipped_byte(1, len(frames[10]) + 5)  # inside frame 11's payload
    with pytest.raises(fwdiff.MismatchError, match="chunk 1"):
        fwdiff.compare_parsers(
            vehicle_decoder(), qlcore.CoreV2Decoder(VEHICLE_RECEIVES), stream, c_stream=flipped
        )


def test_a_stricter_accept_set_on_one_side_is_caught() -> None:
    frames, _ = fuzz.v2_frames(fuzz.uplink_messages(np.random.default_rng(602), 200))
    stream = fwdiff.Stream([b"".join(frames)], [True])
    with pytest.raises(fwdiff.MismatchError):
        fwdiff.compare_parsers(vehicle_decoder(), qlcore.CoreV2Decoder([v2.MsgId.SETPOINT]), stream)


# ----------------------------------------------------------------------------- encoding
def test_crc_matches_the_catalogue_value_and_python() -> None:
    lib = qlcore.core().lib
    assert lib.ql_host_crc16(b"123456789", 9) == CRC_CHECK
    rng = np.random.default_rng(7)
    for _ in range(200):
        b = rng.integers(0, 256, int(rng.integers(0, 60)), dtype=np.uint8).tobytes()
        assert lib.ql_host_crc16(b, len(b)) == crc16(b)


def test_setpoint_frames_encode_to_the_same_bytes() -> None:
    import ctypes as ct

    lib = qlcore.core().lib
    out = (ct.c_uint8 * 64)()
    for sp in fuzz.setpoints(np.random.default_rng(8), 500, 90.0):
        ref = v2.encode(sp)
        _, seq, payload = v2.encode_payload(sp)
        fields = (ct.c_int16 * 5)(*[int(x) for x in v2._SETPOINT.unpack(payload)])
        n = lib.ql_host_v2_encode_setpoint(fields, seq, out)
        assert bytes(out[:n]) == ref
    assert isinstance(sp, Setpoint)
