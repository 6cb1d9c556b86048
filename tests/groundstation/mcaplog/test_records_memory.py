"""What a long-running log keeps in memory per chunk: the summary's chunk index, encoded at
once (~330 bytes with 25 channels), not as record objects (~2.3 kB). A real-time shell ends a
chunk every 0.15 s (`REALTIME_FLUSH_INTERVAL_S`): objects would grow it by ~56 MB an hour."""

from __future__ import annotations

import gc
import io
import tracemalloc

from mcap.reader import make_reader
from mcap.writer import CompressionType

from groundstation.mcaplog.records import McapRecordWriter

CHANNELS = 25
CHUNKS = 400


class Sink(io.RawIOBase):
    """A stream that keeps nothing (the file's bytes are not the writer's memory)."""

    def writable(self) -> bool:
        return True

    def __init__(self) -> None:
        self.n = 0

    def write(self, b: object) -> int:
        k = len(memoryview(b))  # type: ignore[arg-type]
        self.n += k
        return k

    def tell(self) -> int:
        return self.n


def test_each_chunk_keeps_a_few_hundred_bytes_and_the_summary_indexes_them_all() -> None:
    w = McapRecordWriter(Sink(), 1 << 24, CompressionType.ZSTD)
    w.start(profile="quadlink", library="test")
    sid = w.register_schema(name="s", encoding="jsonschema", data=b"{}")
    cids = [w.register_channel(topic=f"/t{i}", message_encoding="json", schema_id=sid)
            for i in range(CHANNELS)]  # fmt: skip
    t = 0

    def chunk() -> None:
        nonlocal t
        for cid in cids:
            for _ in range(4):
                t += 1_000_000
                w.add_message(channel_id=cid, log_time=t, data=b'{"x":1.5}', publish_time=t,
                              sequence=0)  # fmt: skip
        w.flush()

    for _ in range(20):  # warm: buffers, caches
        chunk()
    gc.collect()
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for _ in range(CHUNKS):
        chunk()
    gc.collect()
    kept = (tracemalloc.get_traced_memory()[0] - before) / CHUNKS
    tracemalloc.stop()
    assert kept < 600, f"{kept:.0f} bytes kept per chunk"
    # and the summary still indexes every chunk with every channel's message index
    out2 = io.BytesIO()
    w2 = McapRecordWriter(out2, 1 << 24, CompressionType.ZSTD)
    w2.start(profile="quadlink", library="test")
    sid = w2.register_schema(name="s", encoding="jsonschema", data=b"{}")
    cid = w2.register_channel(topic="/a", message_encoding="json", schema_id=sid)
    for k in range(30):
        w2.add_message(channel_id=cid, log_time=k, data=b"{}", publish_time=k, sequence=k)
        w2.flush()
    w2.finish()
    out2.seek(0)
    s = make_reader(out2).get_summary()
    assert s is not None and len(s.chunk_indexes) == 30
    assert all(list(ci.message_index_offsets) == [cid] for ci in s.chunk_indexes)
