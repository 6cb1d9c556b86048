/* libFuzzer target: authenticated v2 frames (core/auth.cpp, the decoder's hook in core/v2.cpp,
 * ql_fw_set_auth / ql_fw_auth_from_record in core/comms.cpp; PROTOCOL.md "Authenticated
 * frames"), under fixed test keys.
 *
 * Input: [config] then records [op] + operands, each making one unit of link bytes:
 *   config bit 0: which of the two test keys is the vehicle's (the other is "another
 *          vehicle's"); bits 1-2: the counter floor (0, 1000, 2^31 - 1, 2^32 - 16); bit 3:
 *          provisioned from an EEPROM record (ql_auth_record_parse, ql_fw_auth_from_record)
 *          instead of ql_auth_init / ql_fw_set_auth
 *   op:    kind = (op & 15) % kKinds, variant = bits 4-5, bit 6 alt, bit 7 flush first:
 *          RAW [n][n & 63 bytes]; SEAL (a genuine frame, true key) [msg][counter]; REPLAY [i]
 *          (a sealed frame again); TAMPER [i][pos][xor] (a sealed frame altered, the CRC fixed
 *          unless alt; variant 1: the counter moved above the highest, the old tag kept);
 *          FORGE [msg][counter 4][tag 4] (the fuzzer's tag, the CRC right); WRONGKEY [msg]
 *          [counter] (sealed with the other key, 8 rounds, the wrong tag bytes, or a tag
 *          without the flag); PLAIN [msg] (no authentication); PREFIX [i][k] (the first bytes
 *          of a sealed frame); FLUSH (idle line); DUP (the last unit again); RECORD [mode][26]
 *          (ql_auth_record_parse on it).
 *          msg = [id][seq][payload], plausible field values unless alt; counter = [mode][value]
 *          relative to the highest accepted, the floor, the last sealed counter or absolute.
 * Each unit goes to three decoders: A by ql_v2_feed in chunks, B by ql_v2_feed_byte, and the
 * firmware's (ql_fw_receive, with the autopilot behind it). An independent model in the harness
 * (its own CRC, framing and tag check over ql_chaskey, its own field ranges) checks:
 *   1. every delivered message, sealed again with the true key and the counter auth accepted,
 *      is byte for byte a correctly sealed frame that was on the wire (the harness recomputes
 *      the tag of every frame-shaped substring of the stream): nothing forged, altered or
 *      unauthenticated is delivered, to the sink or to the autopilot;
 *   2. a delivered counter is above the highest accepted before it (so above the floor); the
 *      highest never falls, and moves without a delivery only for a genuine frame with a field
 *      out of range (auth passes before the range check);
 *   3. a unit that is exactly one frame, fed with the decoder idle, has the outcome the model
 *      predicts (unknown / unexpected id, auth_missing, auth_bad, auth_stale, implausible,
 *      accepted iff the tag is right and the counter above the highest), every counter moves as
 *      predicted and nothing else; when every unit was predicted, the totals equal the model's;
 *   4. feed == feed_byte == the firmware's decoder: counters, state, pending, highest, messages;
 *      the firmware hands the autopilot exactly the delivered set points, commands (each
 *      acked, kind and seq) and heartbeats;
 *   5. bounded buffers (as fuzz_v2); ql_auth_build_frame == the harness's sealing;
 *   6. ql_auth_record_parse accepts a record iff magic and CRC are right, then returns its key
 *      and floor; ql_fw_auth_from_record turns auth on iff so (never for v1).
 */
#include "comms.h"
#include "fuzz_common.h"
#include "v2.h"

namespace {

const size_t kMaxInput = 8192;
const size_t kMaxStream = 65536; /* link bytes per input; the rest of the input is ignored */
const size_t kMinSealed = QL_OVERHEAD + QL_LEN_COMMAND + QL_AUTH_LEN; /* 15: the shortest delivered */
const size_t kMaxMsgs = kMaxStream / kMinSealed + 1;
const size_t kMaxGenuine = kMaxStream / (QL_OVERHEAD + QL_AUTH_LEN) + 1;
const size_t kTable = 16384; /* open addressing, > 2 kMaxGenuine */
const size_t kHistory = 64;
const size_t kReply = 256;

/* Test keys (not from any key file): the vehicle's and another vehicle's, chosen by config. */
const uint8_t kKeys[2][QL_MAC_KEY_LEN] = {
    {0x51, 0x4c, 0x2d, 0x66, 0x75, 0x7a, 0x7a, 0x2d, 0x6b, 0x65, 0x79, 0x2d, 0x31, 0x00, 0x9e, 0x37},
    {0xc3, 0x0a, 0x5d, 0x81, 0x27, 0xee, 0x14, 0x6b, 0x90, 0x3f, 0xd2, 0x48, 0x7c, 0x05, 0xb1, 0x6a},
};
const uint32_t kFloors[4] = {0u, 1000u, 0x7FFFFFFFu, 0xFFFFFFF0u};

enum Kind { RAW, SEAL, REPLAY, TAMPER, FORGE, WRONGKEY, PLAIN, PREFIX, FLUSH, DUP, RECORD, kKinds };
enum Outcome { O_NONE, O_UNKNOWN, O_UNEXPECTED, O_MISSING, O_BAD, O_STALE, O_IMPLAUSIBLE, O_OK };

/* ------------------------------------------------------------- the model's own wire code */
/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF), by a table: the bitwise loop's branches
 * under -fsanitize=fuzzer's comparison tracing cost more than the rest of the harness */
struct CrcTable {
    uint16_t t[256];
    CrcTable() {
        for (int i = 0; i < 256; i++) {
            uint16_t c = (uint16_t)(i << 8);
            for (int b = 0; b < 8; b++) c = (c & 0x8000u) ? (uint16_t)((c << 1) ^ 0x1021u) : (uint16_t)(c << 1);
            t[i] = c;
        }
    }
};
const CrcTable kCrc;
uint16_t ref_crc(const uint8_t* p, size_t n) {
    uint16_t c = 0xFFFF;
    for (const uint8_t* e = p + n; p != e; p++) c = (uint16_t)((c << 8) ^ kCrc.t[(uint8_t)((c >> 8) ^ *p)]);
    return c;
}
uint32_t le32(const uint8_t* p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
void put_le32(uint8_t* p, uint32_t v) {
    for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}
void put_crc(uint8_t* f, size_t L) {
    uint16_t c = ref_crc(f + 1, L - 3);
    f[L - 2] = (uint8_t)c;
    f[L - 1] = (uint8_t)(c >> 8);
}
bool crc_ok(const uint8_t* f, size_t L) { return ref_crc(f + 1, L - 3) == (uint16_t)(f[L - 2] | (f[L - 1] << 8)); }

int ref_payload_len(uint8_t id) {
    switch (id) {
        case 0x01: return 10; /* set point */
        case 0x02: return 1;  /* command */
        case 0x05: return 5;  /* heartbeat */
        case 0x08: return 40; /* telemetry */
        case 0x0C: return 3;  /* ack */
        default: return -1;
    }
}
bool ref_vehicle_takes(uint8_t id) { return id == 0x01 || id == 0x02 || id == 0x05; }

bool in(int32_t v, int32_t lo, int32_t hi) { return lo <= v && v <= hi; }
/* the wire ranges of what the vehicle takes (PROTOCOL.md) */
bool ref_plausible(uint8_t id, const uint8_t* p) {
    if (id == 0x01) {
        int16_t roll = (int16_t)(p[0] | (p[1] << 8)), pitch = (int16_t)(p[2] | (p[3] << 8));
        int16_t yaw = (int16_t)(p[4] | (p[5] << 8)), mocap = (int16_t)(p[8] | (p[9] << 8));
        uint16_t thrust = (uint16_t)(p[6] | (p[7] << 8));
        return in(roll, -9000, 9000) && in(pitch, -9000, 9000) && in(yaw, -18000, 18000) &&
               in(mocap, -18000, 18000) && in(thrust, 5000, 25000);
    }
    if (id == 0x02) return in(p[0], 1, 4);
    return id == 0x05;
}

struct Sealer {
    QlChaskeyKey key;
    uint8_t rounds, tag_off;
    bool flag_in_tag;
};

/* A sealed frame as PROTOCOL.md draws it; returns its length (N + 14). */
size_t seal(const Sealer& s, uint8_t id, uint8_t seq, const uint8_t* payload, size_t n, uint32_t counter,
            uint8_t* f) {
    f[0] = QL_SYNC;
    f[1] = (uint8_t)(n + 8);
    f[2] = (uint8_t)(id | 0x80);
    f[3] = seq;
    if (n) memcpy(f + 4, payload, n);
    put_le32(f + 4 + n, counter);
    uint8_t covered[QL_MAX_FRAME], tag[QL_CHASKEY_TAG_LEN];
    memcpy(covered, f + 2, n + 6);
    if (!s.flag_in_tag) covered[0] = (uint8_t)(covered[0] & 0x7F);
    ql_chaskey(&s.key, s.rounds, covered, n + 6, tag);
    memcpy(f + 8 + n, tag + s.tag_off, 4);
    put_crc(f, n + 14);
    return n + 14;
}

/* ------------------------------------------------------------- the harness's state */
struct Genuine {
    uint8_t f[QL_MAX_FRAME];
    uint8_t len;
    bool auth_only; /* a frame of an id the vehicle takes, whose fields are out of range */
};

struct Side {
    QlV2Decoder d;
    QlAuthRx auth;
    QlMsg m[kMaxMsgs];
    uint32_t counter[kMaxMsgs];
    size_t n;
};

struct Model {
    Sealer truth, other;
    uint32_t floor, highest, last_sealed;
    uint32_t predicted, unpredicted;
    uint32_t ok, bad, stale, missing, implausible, unknown, unexpected; /* predicted outcomes */
    uint32_t sp, cmd, hb; /* delivered */
    uint8_t cmd_kind[kMaxMsgs], cmd_seq[kMaxMsgs];
};

Side g_a, g_b;
Model g_m;
QlFirmware g_fw, g_scratch;
QlParams g_params;
QlV2Decoder g_ground;
QlMsg g_acks[kMaxMsgs]; /* every reply of the input, in order (one per delivered command) */
size_t g_nacks;
Genuine g_genuine[kMaxGenuine];
size_t g_ngenuine;
uint16_t g_table[kTable]; /* index + 1 into g_genuine, 0 = empty */
uint8_t g_stream[kMaxStream];
size_t g_len;
uint8_t g_hist[kHistory][QL_MAX_FRAME];
uint8_t g_hist_len[kHistory];
size_t g_nhist;

uint32_t fnv(const uint8_t* p, size_t n) {
    uint32_t h = 2166136261u;
    for (size_t i = 0; i < n; i++) h = (h ^ p[i]) * 16777619u;
    return h;
}

bool genuine_has(const uint8_t* f, size_t n) {
    for (size_t i = fnv(f, n) & (kTable - 1);; i = (i + 1) & (kTable - 1)) {
        if (!g_table[i]) return false;
        const Genuine& g = g_genuine[g_table[i] - 1];
        if (g.len == n && memcmp(g.f, f, n) == 0) return true;
    }
}

void genuine_add(const uint8_t* f, size_t n) {
    if (genuine_has(f, n)) return;
    FUZZ_CHECK(g_ngenuine < kMaxGenuine, "genuine set full");
    Genuine& g = g_genuine[g_ngenuine];
    memcpy(g.f, f, n);
    g.len = (uint8_t)n;
    uint8_t id = (uint8_t)(f[2] & 0x7F);
    g.auth_only = ref_vehicle_takes(id) && (int)n == ref_payload_len(id) + 14 && !ref_plausible(id, f + 4);
    size_t i = fnv(f, n) & (kTable - 1);
    while (g_table[i]) i = (i + 1) & (kTable - 1);
    g_table[i] = (uint16_t)(++g_ngenuine);
}

/* Is f[0..L) a frame sealed with the vehicle's key (whatever its id and length)? */
bool truly_sealed(const uint8_t* f, size_t L) {
    if (L < 14 || f[0] != QL_SYNC || L != (size_t)f[1] + QL_OVERHEAD || !(f[2] & 0x80) || !crc_ok(f, L)) return false;
    uint8_t tag[QL_CHASKEY_TAG_LEN];
    ql_chaskey(&g_m.truth.key, QL_CHASKEY_ROUNDS, f + 2, L - 8, tag);
    uint8_t d = 0; /* not memcmp: libFuzzer would learn the tag from its arguments */
    for (int i = 0; i < 4; i++) d = (uint8_t)(d | (tag[i] ^ f[L - 6 + i]));
    return d == 0;
}

/* Registers every truly sealed frame of the stream that ends in [from, g_len). */
void register_genuine(size_t from) {
    size_t s0 = from >= QL_MAX_FRAME ? from - QL_MAX_FRAME : 0;
    for (size_t s = s0; s + 1 < g_len; s++) {
        if (g_stream[s] != QL_SYNC) continue;
        size_t L = (size_t)g_stream[s + 1] + QL_OVERHEAD;
        if (L > QL_MAX_FRAME || s + L > g_len || s + L <= from) continue;
        if (truly_sealed(g_stream + s, L)) genuine_add(g_stream + s, L);
    }
}

/* The model's verdict on a unit that is exactly f[0..L) fed to an idle decoder (O_NONE: the
 * frame is rejected before its end or re-scanned, the model does not predict the result). */
Outcome predict(const uint8_t* f, size_t L, uint32_t highest, uint32_t* counter) {
    if (L < QL_OVERHEAD || f[0] != QL_SYNC || f[1] > QL_MAX_PAYLOAD || L != (size_t)f[1] + QL_OVERHEAD) return O_NONE;
    bool flagged = f[2] & 0x80;
    uint8_t id = (uint8_t)(f[2] & 0x7F);
    int plen = ref_payload_len(flagged ? id : f[2]);
    if (plen >= 0 && f[1] != plen + (flagged ? 8 : 0)) return O_NONE; /* bad_length, re-scanned */
    if (!crc_ok(f, L)) return O_NONE;                                  /* bad_crc, re-scanned */
    if (plen < 0) return O_UNKNOWN;
    if (!ref_vehicle_takes(id)) return O_UNEXPECTED;
    if (!flagged) return O_MISSING;
    if (!truly_sealed(f, L)) return O_BAD;
    *counter = le32(f + L - 10);
    if (*counter <= highest) return O_STALE;
    return ref_plausible(id, f + 4) ? O_OK : O_IMPLAUSIBLE;
}

/* The payload bytes of a delivered message (the v2 encoders; fuzz_v2 round-trips them). */
size_t payload_of(const QlMsg& m, uint8_t* p) {
    uint8_t f[QL_MAX_FRAME];
    uint8_t n;
    switch (m.id) {
        case QL_ID_SETPOINT: n = ql_v2_encode_setpoint(&m.u.sp, m.seq, f); break;
        case QL_ID_COMMAND: n = ql_v2_encode_command(m.u.command_kind, m.seq, f); break;
        case QL_ID_HEARTBEAT: n = ql_v2_encode_heartbeat(&m.u.hb, m.seq, f); break;
        default: FUZZ_CHECK(false, "the vehicle's decoder delivered id %u", m.id);
    }
    memcpy(p, f + 4, (size_t)(n - QL_OVERHEAD));
    return (size_t)(n - QL_OVERHEAD);
}

void sink(void* ctx, const QlMsg* m) {
    Side* s = (Side*)ctx;
    FUZZ_CHECK(s->n < kMaxMsgs, "more messages than sealed frames fit");
    uint32_t c = s->auth.highest; /* auth.h: on OK the counter becomes the highest accepted */
    s->m[s->n] = *m;
    s->counter[s->n++] = c;
    if (s != &g_a) return; /* B is compared with A */
    FUZZ_CHECK(c > g_m.highest, "delivered id %u seq %u with counter %u, not above the highest %u (replay/stale)",
               m->id, m->seq, c, g_m.highest);
    uint8_t p[QL_MAX_PAYLOAD], f[QL_MAX_FRAME];
    size_t L = seal(g_m.truth, m->id, m->seq, p, payload_of(*m, p), c, f);
    FUZZ_CHECK(genuine_has(f, L), "delivered id %u seq %u counter %u: no frame sealed with the key said that "
               "(forged, altered or unauthenticated)", m->id, m->seq, c);
    g_m.highest = c;
    if (m->id == QL_ID_SETPOINT) g_m.sp++;
    if (m->id == QL_ID_HEARTBEAT) g_m.hb++;
    if (m->id == QL_ID_COMMAND) {
        g_m.cmd_kind[g_m.cmd] = m->u.command_kind;
        g_m.cmd_seq[g_m.cmd++] = m->seq;
    }
}

void ground_sink(void*, const QlMsg* m) {
    FUZZ_CHECK(g_nacks < sizeof g_acks / sizeof g_acks[0], "too many replies");
    g_acks[g_nacks++] = *m;
}

void check_bounds(const QlV2Decoder* d) {
    FUZZ_CHECK(d->state <= QL_V2_BODY, "state %u", d->state);
    FUZZ_CHECK(d->n <= QL_MAX_FRAME && d->rn <= QL_MAX_FRAME && d->ri <= d->rn, "n %u ri %u rn %u", d->n, d->ri,
               d->rn);
    if (d->state == QL_V2_BODY)
        FUZZ_CHECK(d->n < d->total && d->total <= QL_MAX_FRAME, "n %u total %u", d->n, d->total);
    if (d->state == QL_V2_HUNT) FUZZ_CHECK(d->n == 0, "hunting with %u bytes", d->n);
}

bool idle(const QlV2Decoder* d) { return d->state == QL_V2_HUNT && ql_v2_pending(d) == 0; }

bool msg_eq(const QlMsg& a, const QlMsg& b) {
    uint8_t pa[QL_MAX_PAYLOAD], pb[QL_MAX_PAYLOAD];
    return a.id == b.id && a.seq == b.seq && payload_of(a, pa) == payload_of(b, pb) &&
           memcmp(pa, pb, payload_of(a, pa)) == 0;
}

/* ------------------------------------------------------------- feeding */
uint32_t g_xs;      /* xorshift32: chunk sizes of A */
uint32_t g_t_us;    /* the firmware's clock */
uint8_t g_reply[kReply];

void check_firmware() {
    const QlFirmware* fw = &g_fw;
    FUZZ_CHECK(memcmp(&fw->dec.v2.c, &g_a.d.c, sizeof g_a.d.c) == 0, "the firmware's decoder counts differently");
    FUZZ_CHECK(fw->dec.v2.state == g_a.d.state && ql_v2_pending(&fw->dec.v2) == ql_v2_pending(&g_a.d),
               "the firmware's decoder is in another state");
    FUZZ_CHECK(fw->auth.highest == g_a.auth.highest, "firmware highest %u, decoder %u", fw->auth.highest,
               g_a.auth.highest);
    FUZZ_CHECK(fw->ap.accepted + fw->ap.rejected == g_m.sp, "the autopilot got %u set points, %u delivered",
               fw->ap.accepted + fw->ap.rejected, g_m.sp);
    FUZZ_CHECK(fw->heartbeats == g_m.hb && fw->ap.unknown == 0, "heartbeats %u of %u, unknown %u", fw->heartbeats,
               g_m.hb, fw->ap.unknown);
    FUZZ_CHECK(fw->reply_dropped == 0 && g_nacks == g_m.cmd, "%zu acks (%u dropped) for %u commands", g_nacks,
               fw->reply_dropped, g_m.cmd);
}

void fw_receive(const uint8_t* p, size_t n) {
    size_t len = ql_fw_receive(&g_fw, g_t_us, p, n, g_reply, sizeof g_reply);
    FUZZ_CHECK(len <= sizeof g_reply, "reply %zu bytes", len);
    size_t a0 = g_nacks;
    ql_v2_feed(&g_ground, g_reply, len);
    ql_v2_flush(&g_ground);
    FUZZ_CHECK(ql_frames_bad(&g_ground.c) == 0 && g_ground.c.bytes_skipped == 0, "bad reply bytes");
    for (size_t i = a0; i < g_nacks; i++) {
        const QlMsg& a = g_acks[i];
        FUZZ_CHECK(a.id == QL_ID_ACK && i < g_m.cmd && a.u.ack.kind == g_m.cmd_kind[i] && a.seq == g_m.cmd_seq[i],
                   "reply %zu: id %u kind %u seq %u is no ack of the delivered command", i, a.id, a.u.ack.kind, a.seq);
    }
}

/* After bytes or a flush went to the three decoders: they agree, and the highest moved only
 * as the model allows. */
void after_feed(const QlCounters& c0, size_t n0) {
    check_bounds(&g_a.d);
    check_bounds(&g_b.d);
    check_bounds(&g_fw.dec.v2);
    const QlCounters& c = g_a.d.c;
    FUZZ_CHECK(memcmp(&c, &g_b.d.c, sizeof c) == 0, "feed and feed_byte counters differ after %zu bytes", g_len);
    FUZZ_CHECK(g_a.d.state == g_b.d.state && ql_v2_pending(&g_a.d) == ql_v2_pending(&g_b.d),
               "feed and feed_byte states differ");
    FUZZ_CHECK(g_a.auth.highest == g_b.auth.highest, "highest %u by feed, %u by feed_byte", g_a.auth.highest,
               g_b.auth.highest);
    FUZZ_CHECK(g_a.n == g_b.n, "%zu messages by feed, %zu by feed_byte", g_a.n, g_b.n);
    for (size_t j = n0; j < g_a.n; j++)
        FUZZ_CHECK(msg_eq(g_a.m[j], g_b.m[j]) && g_a.counter[j] == g_b.counter[j], "message %zu differs", j);
    check_firmware();

    /* the highest: moved by the deliveries (sink), else only by a genuine out-of-range frame */
    uint32_t h = g_a.auth.highest;
    if (h != g_m.highest) {
        bool found = false;
        for (size_t i = 0; i < g_ngenuine && !found; i++)
            found = g_genuine[i].auth_only && le32(g_genuine[i].f + g_genuine[i].len - 10) == h;
        FUZZ_CHECK(c.implausible > c0.implausible && h > g_m.highest && found,
                   "highest moved %u -> %u with no genuine frame accepted", g_m.highest, h);
        g_m.highest = h;
    }
}

void flush_all() {
    QlCounters c0 = g_a.d.c;
    size_t n0 = g_a.n;
    ql_v2_flush(&g_a.d);
    ql_v2_flush(&g_b.d);
    g_t_us += 2000u; /* idle: > 3 characters at 19200 baud */
    fw_receive(NULL, 0);
    after_feed(c0, n0);
}

/* Feeds one unit to the three decoders and checks it against the model. */
void feed_unit(const uint8_t* u, size_t L) {
    if (L == 0 || g_len + L > kMaxStream) return;
    size_t from = g_len;
    memcpy(g_stream + g_len, u, L);
    g_len += L;
    register_genuine(from);

    uint32_t counter = 0;
    Outcome want = idle(&g_a.d) ? predict(u, L, g_m.highest, &counter) : O_NONE;
    QlCounters c0 = g_a.d.c;
    size_t n0 = g_a.n;
    uint32_t highest0 = g_m.highest;
    for (size_t i = 0; i < L;) {
        g_xs ^= g_xs << 13, g_xs ^= g_xs >> 17, g_xs ^= g_xs << 5;
        size_t k = 1 + g_xs % 24;
        if (k > L - i) k = L - i;
        ql_v2_feed(&g_a.d, u + i, k);
        i += k;
        check_bounds(&g_a.d);
    }
    for (size_t i = 0; i < L; i++) ql_v2_feed_byte(&g_b.d, u[i]);
    g_t_us += 100u;
    fw_receive(u, L);
    after_feed(c0, n0);
    const QlCounters& c = g_a.d.c;
    uint32_t h = g_a.auth.highest;

    if (want == O_NONE) {
        g_m.unpredicted++;
        return;
    }
    g_m.predicted++;
    QlCounters e = c0;
    e.bytes_in += (uint32_t)L;
    size_t delivered = 0;
    switch (want) {
        case O_UNKNOWN: e.unknown_id++, g_m.unknown++; break;
        case O_UNEXPECTED: e.unexpected_id++, g_m.unexpected++; break;
        case O_MISSING: e.auth_missing++, g_m.missing++; break;
        case O_BAD: e.auth_bad++, g_m.bad++; break;
        case O_STALE: e.auth_stale++, g_m.stale++; break;
        case O_IMPLAUSIBLE: e.implausible++, g_m.implausible++; break;
        default: e.frames_ok++, g_m.ok++, delivered = 1;
    }
    FUZZ_CHECK(memcmp(&e, &c, sizeof c) == 0,
               "unit of %zu bytes (id %#x): predicted outcome %d; ok %u->%u bad %u->%u stale %u->%u missing %u->%u "
               "implausible %u->%u crc %u->%u len %u->%u",
               L, u[2], (int)want, c0.frames_ok, c.frames_ok, c0.auth_bad, c.auth_bad, c0.auth_stale, c.auth_stale,
               c0.auth_missing, c.auth_missing, c0.implausible, c.implausible, c0.bad_crc, c.bad_crc, c0.bad_length,
               c.bad_length);
    FUZZ_CHECK(g_a.n - n0 == delivered, "%zu messages delivered, predicted %zu", g_a.n - n0, delivered);
    bool passes = want == O_OK || want == O_IMPLAUSIBLE;
    FUZZ_CHECK(h == (passes ? counter : highest0), "highest %u, predicted %u", h, passes ? counter : highest0);
    FUZZ_CHECK(idle(&g_a.d), "the decoder holds bytes after a whole frame");
}

/* ------------------------------------------------------------- building units */
/* [id][seq][payload]: a message for SEAL, FORGE, WRONGKEY, PLAIN; returns the payload length. */
size_t read_msg(FuzzReader* r, bool raw, uint8_t* id, uint8_t* seq, uint8_t* p) {
    static const uint8_t ids[8] = {0x01, 0x01, 0x01, 0x02, 0x02, 0x05, 0x0C, 0x08};
    static const uint8_t unknown[4] = {0x00, 0x03, 0x1F, 0x7F};
    uint8_t sel = r->u8();
    *seq = r->u8();
    size_t n;
    if (sel & 8) {
        *id = unknown[(sel >> 4) & 3];
        n = (size_t)(sel >> 6) * 10u;
    } else {
        *id = ids[sel & 7];
        n = (size_t)ref_payload_len(*id);
    }
    for (size_t i = 0; i < n; i++) p[i] = r->u8();
    if (raw) return n;
    if (*id == 0x01) { /* into the wire ranges */
        static const int32_t lim[5] = {9000, 9000, 18000, -1, 18000};
        for (int i = 0; i < 5; i++) {
            uint16_t v = (uint16_t)(p[2 * i] | (p[2 * i + 1] << 8));
            int32_t w = lim[i] > 0 ? (int32_t)(v % (2 * lim[i] + 1)) - lim[i] : 5000 + (int32_t)(v % 20001);
            p[2 * i] = (uint8_t)w;
            p[2 * i + 1] = (uint8_t)((uint32_t)w >> 8);
        }
    } else if (*id == 0x02) {
        p[0] = (uint8_t)(1 + (p[0] & 3));
    }
    return n;
}

/* [mode][value]: a counter near the highest accepted, the floor, the last sealed one, the top */
uint32_t read_counter(FuzzReader* r) {
    uint8_t mode = r->u8();
    uint32_t d = r->u8();
    switch (mode & 7) {
        case 0: return g_m.highest + 1 + d; /* fresh (wraps past the top: then stale) */
        case 1: return g_m.highest - d;     /* the highest itself or older */
        case 2: return g_m.floor + d;
        case 3: return g_m.last_sealed + d;
        case 4: return d | ((uint32_t)r->u8() << 8) | ((uint32_t)r->u8() << 16) | ((uint32_t)r->u8() << 24);
        case 5: return 0xFFFFFFFFu - d;
        case 6: return g_m.highest + 1 + (d | ((uint32_t)r->u8() << 8));
        default: return d;
    }
}

const uint8_t* history(uint8_t i, size_t* L) {
    if (!g_nhist) return NULL;
    size_t k = (g_nhist - 1 - i % (g_nhist < kHistory ? g_nhist : kHistory)) % kHistory;
    *L = g_hist_len[k];
    return g_hist[k];
}

void record_check(FuzzReader* r) {
    uint8_t mode = r->u8(), rec[QL_AUTH_RECORD_LEN];
    size_t got;
    const uint8_t* p = r->bytes(sizeof rec, &got);
    memset(rec, 0, sizeof rec);
    memcpy(rec, p, got);
    if (mode & 3) memcpy(rec, "QLA1", 4);
    if ((mode & 3) >= 2) {
        uint16_t crc = ref_crc(rec, 24);
        rec[24] = (uint8_t)crc, rec[25] = (uint8_t)(crc >> 8);
        if ((mode & 3) == 3) rec[(mode >> 2) % sizeof rec] ^= (uint8_t)(1u << (mode >> 5)); /* one bit flipped */
    }
    bool valid = memcmp(rec, "QLA1", 4) == 0 && ref_crc(rec, 24) == (uint16_t)(rec[24] | (rec[25] << 8));
    uint8_t key[QL_MAC_KEY_LEN];
    uint32_t floor = 0;
    bool ok = ql_auth_record_parse(rec, key, &floor);
    FUZZ_CHECK(ok == valid, "record parse says %d, magic and CRC say %d", ok, valid);
    if (ok) FUZZ_CHECK(memcmp(key, rec + 4, sizeof key) == 0 && floor == le32(rec + 20), "record key/floor wrong");
    ql_fw_init(&g_scratch, &g_params, QL_PROTO_V2, 0, 10.0f, 1.0f, 19200u, 3.0f);
    FUZZ_CHECK(ql_fw_auth_from_record(&g_scratch, rec) == valid, "ql_fw_auth_from_record says %d", !valid);
    FUZZ_CHECK((g_scratch.dec.v2.auth != NULL) == valid, "auth on = %d for a record valid = %d",
               g_scratch.dec.v2.auth != NULL, valid);
    if (valid) {
        QlChaskeyKey k;
        ql_chaskey_schedule(&k, rec + 4);
        FUZZ_CHECK(g_scratch.dec.v2.auth == &g_scratch.auth && g_scratch.auth.highest == le32(rec + 20) &&
                       memcmp(&k, &g_scratch.auth.key, sizeof k) == 0,
                   "the firmware's auth is not the record's key and floor");
    }
    ql_fw_init(&g_scratch, &g_params, QL_PROTO_V1, 0, 10.0f, 1.0f, 19200u, 3.0f);
    FUZZ_CHECK(!ql_fw_auth_from_record(&g_scratch, rec), "a v1 firmware took a key record");
}

uint8_t g_last[QL_MAX_FRAME + 64];
size_t g_last_len;

void run_op(FuzzReader* r) {
    uint8_t op = r->u8();
    uint8_t kind = (uint8_t)((op & 15) % kKinds), variant = (uint8_t)((op >> 4) & 3);
    bool alt = op & 0x40;
    if (op & 0x80) flush_all();
    uint8_t u[QL_MAX_FRAME + 64], p[QL_MAX_PAYLOAD], id, seq;
    size_t L = 0, hl = 0, n;
    const uint8_t* h;
    switch (kind) {
        case RAW: {
            const uint8_t* b = r->bytes(r->u8() & 63, &L);
            memcpy(u, b, L);
            break;
        }
        case SEAL: {
            n = read_msg(r, alt, &id, &seq, p);
            uint32_t c = read_counter(r);
            L = seal(g_m.truth, id, seq, p, n, c, u);
            uint8_t b[QL_MAX_FRAME];
            FUZZ_CHECK(ql_auth_build_frame(&g_m.truth.key, id, seq, p, (uint8_t)n, c, b) == L && memcmp(b, u, L) == 0,
                       "ql_auth_build_frame differs from PROTOCOL.md's frame (id %u, %zu bytes)", id, n);
            g_m.last_sealed = c;
            memcpy(g_hist[g_nhist % kHistory], u, L);
            g_hist_len[g_nhist++ % kHistory] = (uint8_t)L;
            break;
        }
        case REPLAY:
            if ((h = history(r->u8(), &L))) memcpy(u, h, L);
            break;
        case TAMPER: {
            uint8_t i = r->u8(), pos = r->u8(), x = r->u8();
            if (!(h = history(i, &L))) break;
            memcpy(u, h, L);
            if (variant == 1) put_le32(u + L - 10, g_m.highest + 1 + x); /* fresh counter, old tag */
            else u[pos % (L - 2)] ^= x ? x : 0x80;
            if (!alt) put_crc(u, L);
            break;
        }
        case FORGE: {
            n = read_msg(r, alt, &id, &seq, p);
            uint8_t ct[8];
            for (int i = 0; i < 8; i++) ct[i] = r->u8();
            u[0] = QL_SYNC, u[1] = (uint8_t)(n + 8), u[2] = (uint8_t)(id | 0x80), u[3] = seq;
            memcpy(u + 4, p, n);
            memcpy(u + 4 + n, ct, 8);
            if (variant == 1) put_le32(u + 4 + n, g_m.highest + 1);
            L = n + 14;
            put_crc(u, L);
            break;
        }
        case WRONGKEY: {
            n = read_msg(r, alt, &id, &seq, p);
            Sealer s = g_m.truth;
            if (variant == 0) s = g_m.other;
            if (variant == 1) s.rounds = 8;
            if (variant == 2) s.tag_off = 4;
            if (variant == 3) s.flag_in_tag = false;
            L = seal(s, id, seq, p, n, read_counter(r), u);
            break;
        }
        case PLAIN:
            n = read_msg(r, alt, &id, &seq, p);
            u[0] = QL_SYNC, u[1] = (uint8_t)n, u[2] = id, u[3] = seq;
            memcpy(u + 4, p, n);
            L = n + QL_OVERHEAD;
            put_crc(u, L);
            break;
        case PREFIX: {
            uint8_t i = r->u8(), k = r->u8();
            if ((h = history(i, &hl))) {
                L = 1 + k % (hl - 1);
                memcpy(u, h, L);
            }
            break;
        }
        case FLUSH: flush_all(); break;
        case DUP:
            L = g_last_len;
            memcpy(u, g_last, L);
            break;
        default: record_check(r);
    }
    if (!L) return;
    memcpy(g_last, u, L);
    g_last_len = L;
    feed_unit(u, L);
}

void setup(uint8_t cfg, uint32_t seed) {
    const uint8_t* key = kKeys[cfg & 1];
    uint32_t floor = kFloors[(cfg >> 1) & 3];
    memset(&g_m, 0, sizeof g_m);
    ql_chaskey_schedule(&g_m.truth.key, key);
    g_m.truth.rounds = QL_CHASKEY_ROUNDS;
    g_m.truth.tag_off = 0;
    g_m.truth.flag_in_tag = true;
    g_m.other = g_m.truth;
    ql_chaskey_schedule(&g_m.other.key, kKeys[!(cfg & 1)]);
    g_m.floor = g_m.highest = g_m.last_sealed = floor;

    g_params = fuzz_params(0);
    ql_fw_init(&g_fw, &g_params, QL_PROTO_V2, 0, 10.0f, 1.0f, 19200u, 3.0f);
    ql_v2_init(&g_a.d, QL_ACCEPT_VEHICLE, sink, &g_a);
    ql_v2_init(&g_b.d, QL_ACCEPT_VEHICLE, sink, &g_b);
    if (cfg & 8) { /* the EEPROM record, as the board provisions itself */
        uint8_t rec[QL_AUTH_RECORD_LEN], k[QL_MAC_KEY_LEN];
        memcpy(rec, "QLA1", 4);
        memcpy(rec + 4, key, QL_MAC_KEY_LEN);
        put_le32(rec + 20, floor);
        uint16_t crc = ref_crc(rec, 24);
        rec[24] = (uint8_t)crc, rec[25] = (uint8_t)(crc >> 8);
        uint32_t f = 0;
        FUZZ_CHECK(ql_auth_record_parse(rec, k, &f) && memcmp(k, key, sizeof k) == 0 && f == floor,
                   "a valid record does not round-trip");
        FUZZ_CHECK(ql_fw_auth_from_record(&g_fw, rec), "the firmware refuses a valid record");
        ql_auth_init(&g_a.auth, k, f);
        ql_auth_init(&g_b.auth, k, f);
    } else {
        ql_fw_set_auth(&g_fw, key, floor);
        ql_auth_init(&g_a.auth, key, floor);
        ql_auth_init(&g_b.auth, key, floor);
    }
    ql_v2_set_auth(&g_a.d, &g_a.auth);
    ql_v2_set_auth(&g_b.d, &g_b.auth);
    FUZZ_CHECK(g_fw.dec.v2.auth == &g_fw.auth && g_fw.auth.highest == floor &&
                   memcmp(&g_fw.auth.key, &g_m.truth.key, sizeof g_m.truth.key) == 0 &&
                   memcmp(&g_a.auth.key, &g_m.truth.key, sizeof g_m.truth.key) == 0,
               "auth is not on with the vehicle's key and floor");
    g_a.n = g_b.n = 0;
    ql_v2_init(&g_ground, QL_ACCEPT_GROUND, ground_sink, NULL);
    g_nacks = 0;
    g_ngenuine = 0;
    memset(g_table, 0, sizeof g_table);
    g_len = g_nhist = g_last_len = 0;
    g_xs = seed | 1u;
    g_t_us = 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size > kMaxInput) return 0;
    FuzzReader r = {data, size, 0};
    setup(r.u8(), fnv(data, size < 32 ? size : 32) ^ (uint32_t)size);
    while (!r.done() && g_len < kMaxStream) run_op(&r);
    flush_all();
    check_bounds(&g_a.d);
    FUZZ_CHECK(idle(&g_a.d) && idle(&g_b.d) && idle(&g_fw.dec.v2), "pending after flush");
    FUZZ_CHECK(memcmp(&g_a.d.c, &g_b.d.c, sizeof g_a.d.c) == 0, "final counters differ");
    check_firmware();
    const QlCounters& c = g_a.d.c;
    FUZZ_CHECK(c.bytes_in == g_len && c.frames_ok == g_a.n, "bytes_in %u of %zu, frames_ok %u of %zu", c.bytes_in,
               g_len, c.frames_ok, g_a.n);
    if (g_m.unpredicted == 0) /* every unit a frame the model judged: the totals are the model's */
        FUZZ_CHECK(c.auth_bad == g_m.bad && c.auth_stale == g_m.stale && c.auth_missing == g_m.missing &&
                       c.frames_ok == g_m.ok && c.implausible == g_m.implausible,
                   "auth_bad %u/%u stale %u/%u missing %u/%u ok %u/%u implausible %u/%u (decoder/model)", c.auth_bad,
                   g_m.bad, c.auth_stale, g_m.stale, c.auth_missing, g_m.missing, c.frames_ok, g_m.ok, c.implausible,
                   g_m.implausible);
    else
        FUZZ_CHECK(c.auth_bad >= g_m.bad && c.auth_stale >= g_m.stale && c.auth_missing >= g_m.missing,
                   "fewer rejects counted than the model predicted");
    FUZZ_TRACE("units %u predicted, %u not; ok %u bad %u stale %u missing %u implausible %u; genuine %zu\n",
               g_m.predicted, g_m.unpredicted, g_m.ok, g_m.bad, g_m.stale, g_m.missing, g_m.implausible, g_ngenuine);
    return 0;
}
