/* libFuzzer target: the v1 byte parser (core/v1.cpp), the thesis's 9-byte window.
 *
 * Input: raw link bytes. Fed in chunks (sizes from a hash of the input) to one decoder and a
 * byte at a time to another, with idle flushes at the same places. Checked:
 *   - chunked == bytewise (messages and counters);
 *   - the window never holds more than 9 bytes;
 *   - conservation: bytes_in = bytes_skipped + 9 frames_ok + pending;
 *   - every set point is in v1's wire range (tilt +-20 deg, yaw +-180 deg, 1000..2000 us) and
 *     whole degrees / whole microseconds, seq 0.
 */
#include "fuzz_common.h"
#include "v1.h"

namespace {

const size_t kMaxInput = 8192;

struct Msgs {
    QlSetpointWire sp[kMaxInput / QL_V1_FRAME_LEN + 1];
    size_t n;
};

void collect(void* ctx, const QlMsg* m) {
    Msgs* s = (Msgs*)ctx;
    FUZZ_CHECK(m->id == QL_ID_SETPOINT && m->seq == 0, "v1 message id %u seq %u", m->id, m->seq);
    FUZZ_CHECK(s->n < sizeof s->sp / sizeof s->sp[0], "more set points than windows");
    const QlSetpointWire& w = m->u.sp;
    const int tl = QL_V1_TILT_LIMIT_DEG * QL_CDEG, yl = QL_V1_YAW_LIMIT_DEG * QL_CDEG;
    FUZZ_CHECK(w.roll_cdeg >= -tl && w.roll_cdeg <= tl && w.pitch_cdeg >= -tl && w.pitch_cdeg <= tl,
               "tilt %d %d", w.roll_cdeg, w.pitch_cdeg);
    FUZZ_CHECK(w.yaw_cdeg >= -yl && w.yaw_cdeg <= yl && w.yaw_mocap_cdeg >= -yl && w.yaw_mocap_cdeg <= yl,
               "yaw %d %d", w.yaw_cdeg, w.yaw_mocap_cdeg);
    FUZZ_CHECK(w.thrust_dus >= QL_V1_THRUST_MIN_US * QL_DUS && w.thrust_dus <= QL_V1_THRUST_MAX_US * QL_DUS,
               "thrust %u", w.thrust_dus);
    FUZZ_CHECK(w.roll_cdeg % QL_CDEG == 0 && w.yaw_mocap_cdeg % QL_CDEG == 0 && w.thrust_dus % QL_DUS == 0,
               "v1 set point not in whole units");
    s->sp[s->n++] = w;
}

Msgs g_a, g_b;

void check(const QlV1Decoder* d) {
    FUZZ_CHECK(d->n <= QL_V1_FRAME_LEN, "window holds %u bytes", d->n);
    FUZZ_CHECK(d->c.bytes_in == d->c.bytes_skipped + QL_V1_FRAME_LEN * d->c.frames_ok + d->n,
               "bytes_in %u != skipped %u + 9 x %u + %u", d->c.bytes_in, d->c.bytes_skipped, d->c.frames_ok, d->n);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size > kMaxInput) return 0;
    QlV1Decoder a, b;
    g_a.n = g_b.n = 0;
    ql_v1_init(&a, collect, &g_a);
    ql_v1_init(&b, collect, &g_b);
    uint32_t h = 2166136261u ^ (uint32_t)size;
    for (size_t i = 0; i < size && i < 16; i++) h = (h ^ data[i]) * 16777619u;
    size_t i = 0;
    while (i < size) {
        h ^= h << 13, h ^= h >> 17, h ^= h << 5;
        size_t k = 1 + h % 40;
        if (k > size - i) k = size - i;
        ql_v1_feed(&a, data + i, k);
        for (size_t j = 0; j < k; j++) ql_v1_feed(&b, data + i + j, 1);
        i += k;
        if ((h >> 8) % 7 == 0) {
            ql_v1_flush(&a);
            ql_v1_flush(&b);
        }
        check(&a);
        check(&b);
        FUZZ_CHECK(memcmp(&a.c, &b.c, sizeof a.c) == 0 && a.n == b.n, "chunked and bytewise differ at %zu", i);
    }
    ql_v1_flush(&a);
    check(&a);
    FUZZ_CHECK(a.n == 0 && a.c.bytes_in == size, "after flush: %u pending, bytes_in %u", a.n, a.c.bytes_in);
    FUZZ_CHECK(g_a.n == g_b.n && g_a.n == a.c.frames_ok, "%zu vs %zu set points", g_a.n, g_b.n);
    FUZZ_CHECK(memcmp(g_a.sp, g_b.sp, g_a.n * sizeof g_a.sp[0]) == 0, "set points differ");
    return 0;
}
