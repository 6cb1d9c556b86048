"""Property fuzzing of the streaming decoders: any input, any chunking, any damage.

The ground station's decoder (telemetry, acks, heartbeats), the twin's v2 decoder (setpoints,
commands, heartbeats) and the twin's v1 decoder never raise, keep bounded memory, give the same
result in any chunking as the plain byte-at-a-time machine, and recover on the next intact
frame. Volume runs with measured rates are in test_protocol_corruption.py.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.protocol import v1, v2
from groundstation.protocol.messages import (
    AckReason,
    Command,
    CommandAck,
    CommandKind,
    Failsafe,
    Heartbeat,
    Setpoint,
    Telemetry,
    VehicleMode,
)
from groundstation.protocol.parser import V2Decoder, ground_decoder, vehicle_decoder
from groundstation.protocol.v2 import Message

f = st.floats(-4.0, 4.0)
seq = st.integers(0, 255)
setpoints = st.builds(Setpoint, f, f, f, st.floats(1000.0, 2000.0), f, seq)
v1_setpoints = st.builds(Setpoint, st.floats(-0.35, 0.35), st.floats(-0.35, 0.35), f,
                         st.floats(1000.0, 2000.0), f)  # fmt: skip
commands = st.builds(Command, st.sampled_from(list(CommandKind)), seq)
heartbeats = st.builds(Heartbeat, st.floats(0.0, 1e6), st.just(2), seq)
acks = st.builds(CommandAck, st.sampled_from(list(CommandKind)), seq, st.booleans(), st.just(""),
                 st.sampled_from(list(AckReason)))  # fmt: skip
telemetry = st.builds(
    Telemetry,
    st.floats(0.0, 1e6),
    st.sampled_from(list(VehicleMode)),
    st.booleans(),
    st.floats(0.0, 50.0),
    st.booleans(),
    st.sampled_from(list(Failsafe)),
    st.tuples(f, st.floats(-1.5, 1.5), f),
    st.tuples(f, f, f),
    st.tuples(*[st.floats(1000.0, 2000.0)] * 4),
    st.floats(0.0, 300.0),
    st.integers(0, 65535),
    st.integers(0, 65535),
    st.integers(0, 65535),
    st.none(),
    st.none(),
    seq,
)
uplink: st.SearchStrategy[Message] = st.one_of(setpoints, commands, heartbeats)
downlink: st.SearchStrategy[Message] = st.one_of(telemetry, acks, heartbeats)
chunk_sizes = st.lists(st.integers(1, 70), max_size=60)

DECODERS: dict[str, Callable[[], v1.V1Decoder | V2Decoder]] = {
    "v1": v1.V1Decoder,
    "ground": ground_decoder,
    "vehicle": vehicle_decoder,
}
END = v1.END_BYTE
BOUND = {"v1": v1.FRAME_LEN, "ground": v2.MAX_FRAME, "vehicle": v2.MAX_FRAME}


def chunks(data: bytes, sizes: list[int]) -> list[bytes]:
    out, i = [], 0
    for n in sizes:
        out.append(data[i : i + n])
        i += n
    out.append(data[i:])
    return out


def decoded(msg: Message) -> object:
    """What the v2 wire makes of ``msg`` (quantised)."""
    frame = v2.encode(msg)
    return v2.decode_payload(frame[2], frame[3], frame[4:-2])


def reference_v2(dec: V2Decoder, data: bytes) -> list[object]:
    """The plain machine: `_step` on every byte, then on every replay byte, no shortcuts."""
    out: list[object] = []
    for b in data:
        dec._out = []
        dec.counters.bytes_in += 1
        dec._step(b)
        while dec._ri < dec._rn:
            c = dec._replay[dec._ri]
            dec._ri += 1
            dec._step(c)
        out += dec._out
    return out


# ----------------------------------------------------------------------------- any input
@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(DECODERS)), st.binary(max_size=3000), chunk_sizes)
def test_never_raises_and_memory_stays_bounded(which: str, data: bytes, sizes: list[int]) -> None:
    dec = DECODERS[which]()
    for part in chunks(data, sizes):
        dec.feed(part)
        assert dec.pending <= BOUND[which]
    assert dec.counters.bytes_in == len(data)
    dec.flush()
    assert dec.pending == 0
    if isinstance(dec, V2Decoder):
        assert len(dec._frame) == len(dec._replay) == v2.MAX_FRAME  # fixed buffers


frames_and_noise = st.lists(
    st.one_of(
        st.binary(max_size=40),
        uplink.map(v2.encode),
        downlink.map(v2.encode),
        v1_setpoints.map(v1.encode_setpoint),
    ),
    max_size=25,
).map(b"".join)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(DECODERS)), frames_and_noise, chunk_sizes)
def test_any_chunking_gives_the_byte_at_a_time_result(
    which: str, data: bytes, sizes: list[int]
) -> None:
    whole = DECODERS[which]()
    expect = list(whole.feed(data))
    one = DECODERS[which]()
    singles = [m for b in data for m in one.feed(bytes([b]))]
    parts = DECODERS[which]()
    chunked = [m for part in chunks(data, sizes) for m in parts.feed(part)]
    assert singles == chunked == expect
    assert one.counters == parts.counters == whole.counters
    if isinstance(whole, V2Decoder):  # the batching shortcuts change nothing
        ref = DECODERS[which]()
        assert isinstance(ref, V2Decoder)
        assert reference_v2(ref, data) == expect
        assert ref.counters == whole.counters


# ----------------------------------------------------------------------------- recovery
@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200), st.lists(uplink, min_size=1, max_size=4), chunk_sizes)
def test_v2_vehicle_recovers_after_garbage(
    garbage: bytes, msgs: list[Message], sizes: list[int]
) -> None:
    dec = vehicle_decoder()
    data = garbage + b"".join(v2.encode(m) for m in msgs)
    got = [m for part in chunks(data, sizes) for m in dec.feed(part)] + list(dec.flush())
    assert got[-len(msgs) :] == [decoded(m) for m in msgs]


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200), st.lists(downlink, min_size=1, max_size=3), chunk_sizes)
def test_v2_ground_recovers_after_garbage(
    garbage: bytes, msgs: list[Message], sizes: list[int]
) -> None:
    dec = ground_decoder()
    data = garbage + b"".join(v2.encode(m) for m in msgs)
    got = [m for part in chunks(data, sizes) for m in dec.feed(part)] + list(dec.flush())
    assert got[-len(msgs) :] == [decoded(m) for m in msgs]


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200), v1_setpoints, chunk_sizes)
def test_v1_recovers_after_garbage_when_the_packet_has_no_inner_0xff(
    garbage: bytes, sp: Setpoint, sizes: list[int]
) -> None:
    frame = v1.encode_setpoint(sp)
    dec = v1.V1Decoder()
    got = [m for part in chunks(garbage + frame, sizes) for m in dec.feed(part)]
    if END not in frame[:-1]:  # otherwise a window ending inside it may be taken first
        assert got[-1] == v1.decode_setpoint(frame)


@settings(max_examples=500, deadline=None)
@given(st.one_of(uplink, downlink), st.data(), st.one_of(uplink, downlink))
def test_v2_up_to_three_bit_errors_are_never_accepted(
    msg: Message, data: st.DataObject, nxt: Message
) -> None:
    frame = bytearray(v2.encode(msg))
    bits = data.draw(st.sets(st.integers(0, 8 * len(frame) - 1), min_size=1, max_size=3))
    for bit in bits:
        frame[bit // 8] ^= 1 << (bit % 8)
    good = v2.encode(nxt)
    dec = V2Decoder()
    got = list(dec.feed(bytes(frame) + good)) + list(dec.flush())
    assert got == [decoded(nxt)]


@settings(max_examples=300, deadline=None)
@given(st.one_of(uplink, downlink), st.data(), st.one_of(uplink, downlink))
def test_v2_truncated_frame_is_dropped_and_the_next_decoded(
    msg: Message, data: st.DataObject, nxt: Message
) -> None:
    frame = v2.encode(msg)
    cut = data.draw(st.integers(1, len(frame) - 1))
    good = v2.encode(nxt)
    dec = V2Decoder()
    got = list(dec.feed(frame[:cut] + good)) + list(dec.flush())
    if cut == len(frame) - 1 and frame[-1] == v2.SYNC:
        # the one way to lose a frame: the truncated frame completes with the next sync byte
        assert got == [decoded(msg)]
    else:
        assert got == [decoded(nxt)]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.one_of(uplink, downlink), min_size=1, max_size=6), st.data(), chunk_sizes)
def test_v2_duplicated_and_reordered_frames_all_arrive_in_sent_order(
    msgs: list[Message], data: st.DataObject, sizes: list[int]
) -> None:
    order = data.draw(st.lists(st.integers(0, len(msgs) - 1), min_size=1, max_size=12))
    sent = [msgs[i] for i in order]  # duplicates and any order
    dec = V2Decoder()
    stream = b"".join(v2.encode(m) for m in sent)
    got = [m for part in chunks(stream, sizes) for m in dec.feed(part)]
    assert got == [decoded(m) for m in sent]
    assert dec.counters.frames_bad == dec.counters.bytes_skipped == 0


@settings(max_examples=300, deadline=None)
@given(uplink, uplink, st.data(), uplink)
def test_v2_interleaved_frames_give_nothing_false_and_the_next_is_decoded(
    a: Message, b: Message, data: st.DataObject, nxt: Message
) -> None:
    fa, fb = v2.encode(a), v2.encode(b)
    picks = data.draw(st.permutations([0] * len(fa) + [1] * len(fb)))
    ia, ib = iter(fa), iter(fb)
    riffle = bytes(next(ib) if p else next(ia) for p in picks)
    dec = vehicle_decoder()
    got = list(dec.feed(riffle + v2.encode(nxt))) + list(dec.flush())
    assert got[-1] == decoded(nxt)
    assert all(m in (decoded(a), decoded(b), decoded(nxt)) for m in got)


# ----------------------------------------------------------------------------- never hang
def test_adversarial_headers_cost_a_bounded_rescan() -> None:
    """Consistent telemetry headers every 3 bytes: each candidate fails only at its CRC."""
    hdr = bytes([v2.SYNC, v2.PAYLOAD_LEN[v2.MsgId.TELEMETRY], v2.MsgId.TELEMETRY])
    data = hdr * 20_000
    dec = ground_decoder()
    assert dec.feed(data) == []
    c = dec.counters
    assert c.bad_crc >= 19_980 and c.bytes_in == len(data)
    assert dec.pending <= v2.MAX_FRAME
    assert math.isclose(c.bytes_skipped + dec.pending, len(data), abs_tol=0)
