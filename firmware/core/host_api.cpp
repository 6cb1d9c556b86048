/* extern "C" entry points of the host shared library, for the differential tests (ctypes).
 * Not built for the AVR. Messages are returned as QL_HOST_MSG_WORDS int32 words each:
 * [id, seq, fields...] in the order of the wire layouts. */
#include <string.h>

#include "comms.h"
#include "crc16.h"
#include "estimator.h"

#define QL_HOST_MSG_WORDS 24
#define EXPORT extern "C" __attribute__((visibility("default")))

namespace {
struct Sink {
    int32_t* out;
    int cap, n;
};

void put_msg(void* ctx, const QlMsg* m) {
    Sink* s = (Sink*)ctx;
    if (s->n >= s->cap) {
        s->n++;
        return;
    }
    int32_t* w = s->out + s->n * QL_HOST_MSG_WORDS;
    memset(w, 0, sizeof(int32_t) * QL_HOST_MSG_WORDS);
    w[0] = m->id;
    w[1] = m->seq;
    int32_t* f = w + 2;
    switch (m->id) {
        case QL_ID_SETPOINT:
            f[0] = m->u.sp.roll_cdeg, f[1] = m->u.sp.pitch_cdeg, f[2] = m->u.sp.yaw_cdeg;
            f[3] = m->u.sp.thrust_dus, f[4] = m->u.sp.yaw_mocap_cdeg;
            break;
        case QL_ID_COMMAND:
            f[0] = m->u.command_kind;
            break;
        case QL_ID_ACK:
            f[0] = m->u.ack.kind, f[1] = m->u.ack.accepted, f[2] = m->u.ack.reason;
            break;
        case QL_ID_HEARTBEAT:
            f[0] = (int32_t)m->u.hb.uptime_ms, f[1] = m->u.hb.version;
            break;
        case QL_ID_TELEMETRY: {
            const QlTelemetryWire* t = &m->u.tlm;
            int32_t v[] = {(int32_t)t->t_ms, t->mode, t->flags, t->failsafe, t->cal_remaining_10ms,
                           t->roll_cdeg, t->pitch_cdeg, t->yaw_cdeg, t->p_ddeg_s, t->q_ddeg_s, t->r_ddeg_s,
                           t->pulses_dus[0], t->pulses_dus[1], t->pulses_dus[2], t->pulses_dus[3],
                           t->loop_rate_dhz, t->frames_good, t->frames_bad, t->bytes_skipped, t->last_seq,
                           t->last_seq_age_ms};
            memcpy(f, v, sizeof v);
            break;
        }
    }
    s->n++;
}

Sink g_sink;
}  // namespace

EXPORT int ql_host_msg_words(void) { return QL_HOST_MSG_WORDS; }
EXPORT int ql_host_max_rotors(void) { return QL_MAX_ROTORS; }
EXPORT size_t ql_host_sizeof(int what) {
    switch (what) {
        case 0: return sizeof(QlV2Decoder);
        case 1: return sizeof(QlV1Decoder);
        case 2: return sizeof(QlController);
        case 3: return sizeof(QlFirmware);
        case 4: return sizeof(QlParams);
        case 5: return sizeof(QlStatus);
        case 6: return sizeof(QlCounters);
        case 7: return sizeof(QlEstimator);
        case 8: return sizeof(QlAuthRx);
        default: return 0;
    }
}

/* ---------------------------------------------------------------- parsers */
EXPORT void ql_host_v2_init(QlV2Decoder* d, uint32_t accept) { ql_v2_init(d, accept, put_msg, &g_sink); }
EXPORT int ql_host_v2_feed(QlV2Decoder* d, const uint8_t* data, size_t n, int32_t* out, int cap) {
    g_sink = Sink{out, cap, 0};
    ql_v2_feed(d, data, n);
    return g_sink.n;
}
EXPORT int ql_host_v2_flush(QlV2Decoder* d, int32_t* out, int cap) {
    g_sink = Sink{out, cap, 0};
    ql_v2_flush(d);
    return g_sink.n;
}
EXPORT void ql_host_v2_counters(const QlV2Decoder* d, QlCounters* c) { *c = d->c; }
EXPORT int ql_host_v2_pending(const QlV2Decoder* d) { return ql_v2_pending(d); }

EXPORT void ql_host_v1_init(QlV1Decoder* d) { ql_v1_init(d, put_msg, &g_sink); }
EXPORT int ql_host_v1_feed(QlV1Decoder* d, const uint8_t* data, size_t n, int32_t* out, int cap) {
    g_sink = Sink{out, cap, 0};
    ql_v1_feed(d, data, n);
    return g_sink.n;
}
EXPORT int ql_host_v1_flush(QlV1Decoder* d, int32_t* out, int cap) {
    g_sink = Sink{out, cap, 0};
    ql_v1_flush(d);
    return g_sink.n;
}
EXPORT void ql_host_v1_counters(const QlV1Decoder* d, QlCounters* c) { *c = d->c; }
EXPORT int ql_host_v1_pending(const QlV1Decoder* d) { return ql_v1_pending(d); }

EXPORT size_t ql_host_v2_encode_setpoint(const int16_t* f, uint8_t seq, uint8_t* out) {
    QlSetpointWire w = {f[0], f[1], f[2], (uint16_t)f[3], f[4]};
    return ql_v2_encode_setpoint(&w, seq, out);
}
EXPORT uint16_t ql_host_crc16(const uint8_t* data, size_t n) { return ql_crc16(data, n); }

/* ---------------------------------------------------------------- MACs and authenticated frames */
EXPORT void ql_host_chaskey(const uint8_t* key16, int rounds, const uint8_t* m, size_t n, uint8_t* tag16) {
    QlChaskeyKey k;
    ql_chaskey_schedule(&k, key16);
    ql_chaskey(&k, (uint8_t)rounds, m, n, tag16);
}
EXPORT uint64_t ql_host_siphash24(const uint8_t* key16, const uint8_t* m, size_t n) { return ql_siphash24(key16, m, n); }
EXPORT size_t ql_host_auth_build_frame(const uint8_t* key16, uint8_t id, uint8_t seq, const uint8_t* payload,
                                       uint8_t len, uint32_t counter, uint8_t* out) {
    QlChaskeyKey k;
    ql_chaskey_schedule(&k, key16);
    return ql_auth_build_frame(&k, id, seq, payload, len, counter, out);
}
/* a: caller-owned storage of ql_host_sizeof(8) bytes, kept alive as long as d */
EXPORT void ql_host_v2_set_auth(QlV2Decoder* d, QlAuthRx* a, const uint8_t* key16, uint32_t floor) {
    ql_auth_init(a, key16, floor);
    ql_v2_set_auth(d, a);
}
EXPORT uint32_t ql_host_auth_highest(const QlAuthRx* a) { return a->highest; }
EXPORT void ql_host_fw_set_auth(QlFirmware* fw, const uint8_t* key16, uint32_t floor) { ql_fw_set_auth(fw, key16, floor); }
EXPORT int ql_host_fw_auth_from_record(QlFirmware* fw, const uint8_t* rec) { return ql_fw_auth_from_record(fw, rec); }
EXPORT uint32_t ql_host_fw_auth_highest(const QlFirmware* fw) { return fw->auth.highest; }

/* ---------------------------------------------------------------- controller */
EXPORT void ql_host_ctrl_init(QlController* c, const QlParams* p) { ql_ctrl_init(c, p); }
EXPORT void ql_host_ctrl_update(QlController* c, const float* sp, const float* att, const float* rates,
                                float thrust, float dt, float* pulses) {
    ql_ctrl_update(c, sp, att, rates, thrust, dt, pulses);
}
EXPORT void ql_host_ctrl_state(const QlController* c, float* integ, float* rate_sp, float* cmd, int* sat) {
    for (int i = 0; i < 3; i++) integ[i] = c->integrators_us[i], rate_sp[i] = c->rate_setpoint[i], cmd[i] = c->command_us[i];
    *sat = c->saturated;
}
EXPORT void ql_host_ctrl_set_integrators(QlController* c, const float* integ) {
    for (int i = 0; i < 3; i++) c->integrators_us[i] = integ[i];
}

/* ---------------------------------------------------------------- firmware (comms + autopilot) */
EXPORT void ql_host_fw_init(QlFirmware* fw, const QlParams* p, int protocol, uint32_t t_boot_us, float tlm_hz,
                            float hb_hz, uint32_t baud, float idle_chars) {
    ql_fw_init(fw, p, (uint8_t)protocol, t_boot_us, tlm_hz, hb_hz, baud, idle_chars);
}
EXPORT void ql_host_fw_set_reset_cause(QlFirmware* fw, int cause) { ql_fw_set_reset_cause(fw, (uint8_t)cause); }
EXPORT size_t ql_host_fw_receive(QlFirmware* fw, uint32_t t_us, const uint8_t* data, size_t n, uint8_t* out,
                                 size_t cap) {
    return ql_fw_receive(fw, t_us, data, n, out, cap);
}
EXPORT size_t ql_host_fw_outgoing(QlFirmware* fw, uint32_t t_us, uint8_t* out) { return ql_fw_outgoing(fw, t_us, out); }
/* imu: roll, pitch, yaw, p, q, r and, if has_trig, sin_roll, cos_roll, sin_pitch, cos_pitch */
EXPORT void ql_host_fw_step(QlFirmware* fw, uint32_t t_us, const float* imu, int has_trig, float* pulses) {
    QlImuSample s = {imu[0], imu[1], imu[2], imu[3], imu[4], imu[5], has_trig != 0, 0.0f, 1.0f, 0.0f, 1.0f};
    if (has_trig) s.sin_roll = imu[6], s.cos_roll = imu[7], s.sin_pitch = imu[8], s.cos_pitch = imu[9];
    const float* out = ql_fw_step(fw, t_us, &s);
    for (int k = 0; k < fw->ap.p->n_rotors; k++) pulses[k] = out[k];
}
EXPORT void ql_host_fw_status(const QlFirmware* fw, uint32_t t_us, QlStatus* s) { ql_ap_status(&fw->ap, t_us, s); }
EXPORT void ql_host_fw_counters(const QlFirmware* fw, QlCounters* c) { *c = *ql_fw_counters(fw); }
EXPORT uint32_t ql_host_fw_heartbeats(const QlFirmware* fw) { return fw->heartbeats; }
EXPORT void ql_host_fw_calibration(const QlFirmware* fw, float* offsets2, float* biases3, uint32_t* n) {
    offsets2[0] = fw->ap.cal.angle_offsets[0], offsets2[1] = fw->ap.cal.angle_offsets[1];
    for (int i = 0; i < 3; i++) biases3[i] = fw->ap.cal.gyro_biases[i];
    *n = fw->ap.cal.n;
}
/* direct autopilot entry points (the twin's handle_setpoint / handle_command) */
EXPORT void ql_host_ap_setpoint(QlFirmware* fw, uint32_t t_us, const float* v5, int seq) {
    QlSetpoint sp = {v5[0], v5[1], v5[2], v5[3], v5[4], (uint8_t)seq};
    ql_ap_handle_setpoint(&fw->ap, t_us, &sp);
}
EXPORT void ql_host_ap_command(QlFirmware* fw, uint32_t t_us, int kind, uint8_t* ack3) {
    QlAckWire a = ql_ap_handle_command(&fw->ap, t_us, (uint8_t)kind);
    ack3[0] = a.kind, ack3[1] = a.accepted, ack3[2] = a.reason;
}

/* ---------------------------------------------------------------- estimator */
EXPORT void ql_host_est_init(QlEstimator* e, float tau, float tau_flight) { ql_est_init(e, tau, tau_flight); }
/* out: roll, pitch, yaw, p, q, r, sin_roll, cos_roll, sin_pitch, cos_pitch */
EXPORT void ql_host_est_update(QlEstimator* e, const int16_t* raw7, float dt, float* out10) {
    QlImuSample s;
    ql_est_update(e, raw7, dt, &s);
    float v[10] = {s.roll, s.pitch, s.yaw, s.p, s.q, s.r, s.sin_roll, s.cos_roll, s.sin_pitch, s.cos_pitch};
    memcpy(out10, v, sizeof v);
}
EXPORT void ql_host_est_set_integrate_yaw(QlEstimator* e, int on) { e->integrate_yaw = on != 0; }
EXPORT void ql_host_est_set_flight(QlEstimator* e, int on, const float* bias3) { ql_est_set_flight(e, on != 0, bias3); }
