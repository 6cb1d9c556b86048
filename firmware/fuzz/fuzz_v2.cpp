/* libFuzzer target: the v2 byte parser (core/v2.cpp).
 *
 * Input: raw link bytes (seeds: serial/rx and serial/tx of real runs). The same bytes go
 * through two decoders per accept mask (vehicle, ground): one by ql_v2_feed in chunks, one by
 * ql_v2_feed_byte, with idle flushes at the same places; chunk sizes and flush points come
 * from a hash of the input. Checked:
 *   - feed == feed_byte: the same messages, counters and state (v2.h promises it);
 *   - bounded buffers: n <= total <= QL_MAX_FRAME, ri <= rn <= QL_MAX_FRAME (ASan cannot see
 *     an overflow from frame[] into replay[] inside the struct);
 *   - every byte is accounted for: bytes_in = all bytes fed;
 *   - every decoded message is in its wire range and re-encodes to a frame that decodes to it;
 *   - after the final flush nothing is pending and the decoder hunts.
 */
#include "fuzz_common.h"
#include "v2.h"

namespace {

const size_t kMaxInput = 8192;
const size_t kMaxMsgs = kMaxInput / QL_OVERHEAD + 1;

struct Msgs {
    QlMsg m[kMaxMsgs];
    size_t n;
};

void collect(void* ctx, const QlMsg* m) {
    Msgs* s = (Msgs*)ctx;
    FUZZ_CHECK(s->n < kMaxMsgs, "more messages than frames fit");
    s->m[s->n++] = *m;
}

bool msg_eq(const QlMsg& a, const QlMsg& b) {
    if (a.id != b.id || a.seq != b.seq) return false;
    switch (a.id) {
        case QL_ID_SETPOINT: {
            const QlSetpointWire &x = a.u.sp, &y = b.u.sp;
            return x.roll_cdeg == y.roll_cdeg && x.pitch_cdeg == y.pitch_cdeg && x.yaw_cdeg == y.yaw_cdeg &&
                   x.thrust_dus == y.thrust_dus && x.yaw_mocap_cdeg == y.yaw_mocap_cdeg;
        }
        case QL_ID_COMMAND: return a.u.command_kind == b.u.command_kind;
        case QL_ID_ACK:
            return a.u.ack.kind == b.u.ack.kind && a.u.ack.accepted == b.u.ack.accepted &&
                   a.u.ack.reason == b.u.ack.reason;
        case QL_ID_HEARTBEAT: return a.u.hb.uptime_ms == b.u.hb.uptime_ms && a.u.hb.version == b.u.hb.version;
        case QL_ID_TELEMETRY: {
            uint8_t fa[QL_MAX_FRAME], fb[QL_MAX_FRAME];
            ql_v2_encode_telemetry(&a.u.tlm, a.seq, fa);
            ql_v2_encode_telemetry(&b.u.tlm, b.seq, fb);
            return memcmp(fa, fb, QL_OVERHEAD + QL_LEN_TELEMETRY) == 0;
        }
        default: return false;
    }
}

uint8_t encode(const QlMsg& m, uint8_t* out) {
    switch (m.id) {
        case QL_ID_SETPOINT: return ql_v2_encode_setpoint(&m.u.sp, m.seq, out);
        case QL_ID_COMMAND: return ql_v2_encode_command(m.u.command_kind, m.seq, out);
        case QL_ID_ACK: return ql_v2_encode_ack(&m.u.ack, m.seq, out);
        case QL_ID_HEARTBEAT: return ql_v2_encode_heartbeat(&m.u.hb, m.seq, out);
        case QL_ID_TELEMETRY: return ql_v2_encode_telemetry(&m.u.tlm, m.seq, out);
        default: FUZZ_CHECK(false, "decoded unknown id %u", m.id);
    }
    return 0;
}

void check_bounds(const QlV2Decoder* d) {
    FUZZ_CHECK(d->state <= QL_V2_BODY, "state %u", d->state);
    FUZZ_CHECK(d->n <= QL_MAX_FRAME && d->rn <= QL_MAX_FRAME && d->ri <= d->rn, "n %u ri %u rn %u", d->n, d->ri,
               d->rn);
    if (d->state == QL_V2_BODY) FUZZ_CHECK(d->n < d->total && d->total <= QL_MAX_FRAME, "n %u total %u", d->n, d->total);
    if (d->state == QL_V2_HUNT) FUZZ_CHECK(d->n == 0, "hunting with %u bytes", d->n);
}

void check_roundtrip(const QlMsg& m, uint32_t accept) {
    static Msgs again;
    uint8_t f[QL_MAX_FRAME];
    uint8_t len = encode(m, f);
    FUZZ_CHECK(len == QL_OVERHEAD + ql_v2_payload_len(m.id), "encoded length %u", len);
    QlV2Decoder d;
    again.n = 0;
    ql_v2_init(&d, accept, collect, &again);
    ql_v2_feed(&d, f, len);
    FUZZ_CHECK(again.n == 1 && msg_eq(again.m[0], m) && d.c.frames_ok == 1,
               "message id %u does not survive encode/decode", m.id);
}

uint32_t hash(const uint8_t* p, size_t n) {
    uint32_t h = 2166136261u;
    for (size_t i = 0; i < n && i < 32; i++) h = (h ^ p[i]) * 16777619u;
    return h ^ (uint32_t)n;
}

Msgs g_chunked, g_bytewise;

void run(const uint8_t* data, size_t size, uint32_t accept) {
    QlV2Decoder a, b;
    g_chunked.n = g_bytewise.n = 0;
    ql_v2_init(&a, accept, collect, &g_chunked);
    ql_v2_init(&b, accept, collect, &g_bytewise);
    uint32_t h = hash(data, size);
    size_t i = 0;
    while (i < size) {
        h ^= h << 13, h ^= h >> 17, h ^= h << 5; /* xorshift32 */
        size_t k = 1 + h % 80;
        if (k > size - i) k = size - i;
        ql_v2_feed(&a, data + i, k);
        for (size_t j = 0; j < k; j++) ql_v2_feed_byte(&b, data[i + j]);
        i += k;
        if ((h >> 8) % 5 == 0) {
            ql_v2_flush(&a);
            ql_v2_flush(&b);
        }
        check_bounds(&a);
        check_bounds(&b);
        FUZZ_CHECK(memcmp(&a.c, &b.c, sizeof a.c) == 0, "feed and feed_byte counters differ after %zu bytes", i);
        FUZZ_CHECK(a.state == b.state && ql_v2_pending(&a) == ql_v2_pending(&b), "feed and feed_byte states differ");
    }
    ql_v2_flush(&a);
    ql_v2_flush(&b);
    FUZZ_CHECK(memcmp(&a.c, &b.c, sizeof a.c) == 0, "final counters differ");
    FUZZ_CHECK(g_chunked.n == g_bytewise.n, "%zu messages by feed, %zu by feed_byte", g_chunked.n, g_bytewise.n);
    for (size_t j = 0; j < g_chunked.n; j++)
        FUZZ_CHECK(msg_eq(g_chunked.m[j], g_bytewise.m[j]), "message %zu differs", j);
    FUZZ_CHECK(a.c.bytes_in == size, "bytes_in %u of %zu", a.c.bytes_in, size);
    FUZZ_CHECK(a.c.frames_ok == g_chunked.n, "frames_ok %u, %zu messages", a.c.frames_ok, g_chunked.n);
    FUZZ_CHECK(a.c.bytes_skipped <= size, "skipped %u of %zu", a.c.bytes_skipped, size);
    FUZZ_CHECK(ql_v2_pending(&a) == 0 && a.state == QL_V2_HUNT, "pending after flush");
    for (size_t j = 0; j < g_chunked.n; j++) {
        const QlMsg& m = g_chunked.m[j];
        FUZZ_CHECK(m.id < 32 && (accept & (1u << m.id)), "id %u outside the accept mask", m.id);
        check_roundtrip(m, accept);
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size > kMaxInput) return 0;
    run(data, size, QL_ACCEPT_VEHICLE);
    run(data, size, QL_ACCEPT_GROUND);
    return 0;
}
