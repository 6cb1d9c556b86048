/* libFuzzer target: the whole receive path (core/comms.cpp ql_fw_receive) with the autopilot
 * state machine behind it, driven as the board's loop() drives it (quadlink_apm.ino):
 * receive -> outgoing capture -> step -> outgoing encode, once per loop iteration.
 *
 * Input: [config] then one record per loop iteration: [dt][n][n rx bytes][4 IMU bytes]
 *   config bit 0: protocol (0 v2, 1 v1); bits 1-2: calibration delay; bits 3-4: boot time;
 *          bit 5: reply buffer of 256 bytes instead of the board's 57 (acks are dropped then)
 *   dt:    time since the previous iteration (fuzz_dt_us; long gaps only while disarmed)
 *   n & 63 bytes from the radio (0 too: the idle-line flush needs the call)
 * Checked after every iteration, besides ap_model.h's autopilot invariants:
 *   - replies are whole, valid ACK frames (a ground decoder takes them with no bad frame),
 *     none in v1, never more than the buffer;
 *   - every decoded message is accounted for: frames_ok = set points (accepted + rejected) +
 *     acks (sent + dropped) + heartbeats + unknown;
 *   - telemetry and heartbeats decode on the ground with no bad frame, say the mode and
 *     failsafe of their capture, the vehicle clock (ms) and the uptime to 1 ms, and the age of
 *     the last set point to 1 ms (clamped at 65.535 s).
 */
#include "ap_model.h"
#include "comms.h"
#include "fuzz_common.h"

namespace {

const size_t kBoardTx = QL_OUTGOING_MAX > 4 * QL_ACK_FRAME_LEN ? QL_OUTGOING_MAX : 4 * QL_ACK_FRAME_LEN;

struct Ground {
    QlV2Decoder d;
    QlMsg m[64];
    size_t n;
};

void collect(void* ctx, const QlMsg* m) {
    Ground* g = (Ground*)ctx;
    FUZZ_CHECK(g->n < 64, "too many frames in one buffer");
    g->m[g->n++] = *m;
}

/* Decodes one buffer the vehicle wrote; every byte must belong to a good frame. */
void ground_decode(Ground* g, const uint8_t* p, size_t n) {
    g->n = 0;
    ql_v2_init(&g->d, QL_ACCEPT_GROUND, collect, g);
    ql_v2_feed(&g->d, p, n);
    ql_v2_flush(&g->d);
    FUZZ_CHECK(ql_frames_bad(&g->d.c) == 0 && g->d.c.bytes_skipped == 0,
               "the ground rejects the vehicle's bytes: %u bad, %u skipped (crc %u implausible %u)",
               ql_frames_bad(&g->d.c), g->d.c.bytes_skipped, g->d.c.bad_crc, g->d.c.implausible);
}

QlParams g_params;
QlFirmware g_fw;
ApModel g_m;
Ground g_ground;
uint8_t g_tx[256];
uint8_t g_out[QL_OUTGOING_MAX];

int64_t absdiff(int64_t a, int64_t b) { return a > b ? a - b : b - a; }

void check_receive(uint32_t frames0, uint32_t sp0, uint32_t hb0, uint32_t unk0, uint32_t drop0, uint8_t mode0,
                   size_t len, size_t cap) {
    QlFirmware* fw = &g_fw;
    const QlAutopilot* ap = &fw->ap;
    FUZZ_CHECK(len <= cap, "reply %zu bytes, buffer %zu", len, cap);
    uint32_t sp = ap->accepted + ap->rejected - sp0;
    g_m.offered += sp;
    ground_decode(&g_ground, g_tx, len);
    uint32_t acks = 0;
    for (size_t i = 0; i < g_ground.n; i++) {
        const QlMsg& m = g_ground.m[i];
        FUZZ_CHECK(m.id == QL_ID_ACK, "reply id %u", m.id);
        acks++;
        if (m.u.ack.kind == QL_CMD_ARM && m.u.ack.accepted && m.u.ack.reason == QL_ACK_NONE) g_m.t_armed = g_m.t;
    }
    uint32_t dropped = fw->reply_dropped - drop0;
    if (dropped && ap->mode == QL_MODE_ARMED && mode0 != QL_MODE_ARMED) g_m.t_armed = g_m.t; /* its ack was lost */
    if (fw->protocol == QL_PROTO_V1) FUZZ_CHECK(len == 0 && dropped == 0, "v1 replied");
    if (ap->mode == QL_MODE_CALIBRATING) g_m.calibrated = false;
    const QlCounters* c = ql_fw_counters(fw);
    uint32_t msgs = sp + acks + dropped + (fw->heartbeats - hb0) + (ap->unknown - unk0);
    FUZZ_CHECK(c->frames_ok - frames0 == msgs, "frames_ok +%u but %u messages handled", c->frames_ok - frames0, msgs);
}

void check_outgoing(size_t len, uint8_t mode, uint8_t fs, uint64_t t_capture, bool tlm_due, bool hb_due) {
    FUZZ_CHECK(len <= QL_OUTGOING_MAX, "outgoing %zu bytes", len);
    ground_decode(&g_ground, g_out, len);
    FUZZ_CHECK(g_ground.n == (size_t)tlm_due + (size_t)hb_due, "%zu frames out, expected %d", g_ground.n,
               (int)tlm_due + (int)hb_due);
    uint64_t now = (uint64_t)g_m.t_boot_us + t_capture;
    for (size_t i = 0; i < g_ground.n; i++) {
        const QlMsg& m = g_ground.m[i];
        if (m.id == QL_ID_TELEMETRY) {
            const QlTelemetryWire& t = m.u.tlm;
            FUZZ_CHECK(t.mode == mode && t.failsafe == fs, "telemetry mode %u fs %u, captured %u %u", t.mode,
                       t.failsafe, mode, fs);
            FUZZ_CHECK(!!(t.flags & QL_FLAG_ARMED) == (mode == QL_MODE_ARMED) &&
                           !!(t.flags & QL_FLAG_LED) == (mode == QL_MODE_CALIBRATING),
                       "telemetry flags %#x for mode %u", t.flags, mode);
            int64_t want_ms = (int64_t)(uint32_t)((now + 500) / 1000);
            FUZZ_CHECK(absdiff(t.t_ms, want_ms) <= 1 || absdiff(t.t_ms, want_ms) >= 0xFFFFFFFFll,
                       "telemetry t %u ms, clock says %lld ms", t.t_ms, (long long)want_ms);
            FUZZ_CHECK(!!(t.flags & QL_FLAG_HAS_SEQ) == g_m.has_sp, "has_seq flag %u, model %d",
                       !!(t.flags & QL_FLAG_HAS_SEQ), g_m.has_sp);
            if (g_m.has_sp) {
                uint64_t age = (t_capture - g_m.t_sp + 500) / 1000;
                int64_t want = age > 0xFFFF ? 0xFFFF : (int64_t)age;
                FUZZ_CHECK(absdiff(t.last_seq_age_ms, want) <= 1, "set point age %u ms, it is %llu ms",
                           t.last_seq_age_ms, (unsigned long long)age);
            }
        } else {
            FUZZ_CHECK(m.id == QL_ID_HEARTBEAT && m.u.hb.version == QL_PROTOCOL_VERSION, "outgoing id %u", m.id);
            int64_t want = (int64_t)(uint32_t)((t_capture + 500) / 1000);
            FUZZ_CHECK(absdiff(m.u.hb.uptime_ms, want) <= 1, "uptime %u ms, it is %lld ms", m.u.hb.uptime_ms,
                       (long long)want);
        }
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size > 65536) return 0;
    FuzzReader r = {data, size, 0};
    uint8_t cfg = r.u8();
    g_params = fuzz_params((uint8_t)(cfg >> 1));
    uint32_t boot = fuzz_boot_us((uint8_t)(cfg >> 3));
    size_t cap = (cfg & 0x20) ? sizeof g_tx : kBoardTx;
    QlFirmware* fw = &g_fw;
    ql_fw_init(fw, &g_params, (cfg & 1) ? QL_PROTO_V1 : QL_PROTO_V2, boot, 10.0f, 1.0f, 19200u, 3.0f);
    model_init(&g_m, &g_params, boot);
    while (!r.done()) {
        g_m.t += fuzz_dt_us(r.u8(), fw->ap.mode != QL_MODE_ARMED);
        uint32_t t = model_now_us(&g_m);
        size_t n;
        const uint8_t* rx = r.bytes(r.u8() & 63, &n);
        const QlAutopilot* ap = &fw->ap;
        uint32_t frames0 = ql_fw_counters(fw)->frames_ok, sp0 = ap->accepted + ap->rejected;
        uint32_t acc0 = ap->accepted, hb0 = fw->heartbeats, unk0 = ap->unknown, drop0 = fw->reply_dropped;
        uint8_t mode0 = ap->mode;
        size_t len = ql_fw_receive(fw, t, rx, n, g_tx, cap);
        if (ap->accepted != acc0) {
            g_m.has_sp = true;
            g_m.t_sp = g_m.t;
        }
        check_receive(frames0, sp0, hb0, unk0, drop0, mode0, len, cap);
        model_check_state(&g_m, ap);

        bool send = ql_fw_outgoing_capture(fw, t);
        bool tlm = fw->out.tlm, hb = fw->out.hb;
        FUZZ_CHECK(fw->protocol == QL_PROTO_V2 || !send, "v1 sends");
        uint8_t mode_c = ap->mode, fs_c = ap->failsafe;
        uint64_t t_c = g_m.t;
        QlImuSample s = fuzz_imu(&r);
        uint8_t fs0 = ap->failsafe;
        mode0 = ap->mode;
        const float* pulses = ql_fw_step(fw, t, &s);
        model_after_step(&g_m, ap, mode0, fs0, pulses);
        FUZZ_TRACE("t=%llu us rx %zu reply %zu: mode %u fs %u sp %u/%u pulse0 %g\n", (unsigned long long)g_m.t, n,
                   len, ap->mode, ap->failsafe, ap->accepted, ap->rejected, (double)pulses[0]);
        if (send) check_outgoing(ql_fw_outgoing_encode(fw, g_out), mode_c, fs_c, t_c, tlm, hb);
    }
    return 0;
}
