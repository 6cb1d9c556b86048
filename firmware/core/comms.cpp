#include "comms.h"

#include <string.h>
#include "qlmath.h"

/* ------------------------------------------------------------------ quantisation */
int32_t ql_q_clamped(float x, float scale, int32_t lo, int32_t hi) {
    float v = ql_finitef(x) * scale;
    v = ql_minf(ql_maxf(v, (float)lo), (float)hi);
    int32_t q = (int32_t)floorf(v + 0.5f); /* |v| <= max(|lo|, |hi|): safe to convert */
    return q < lo ? lo : (q > hi ? hi : q);
}

int16_t ql_q_wrapped_angle(float x_rad, int32_t counts_per_deg) {
    float r = ql_wrap_angle(ql_finitef(x_rad));
    int32_t half = 180 * counts_per_deg;
    int32_t v = (int32_t)floorf(r * (QL_DEG_PER_RAD * (float)counts_per_deg) + 0.5f);
    /* (v + half) mod 2 half - half; |v| <= half + 1 here, so no division is needed */
    if (v >= half) v -= 2 * half;
    else if (v < -half) v += 2 * half;
    return (int16_t)v;
}

int16_t ql_q_clamped_angle(float x_rad, int32_t counts_per_deg, float limit_deg) {
    int32_t lim = (int32_t)floorf(limit_deg * (float)counts_per_deg + 0.5f);
    return (int16_t)ql_q_clamped(ql_finitef(x_rad) * QL_DEG_PER_RAD, (float)counts_per_deg, -lim, lim);
}

/* ------------------------------------------------------------------ clock */
static void clock_start(QlClock* c, uint32_t t_us) {
    c->ms = t_us / 1000u;
    c->rem_us = (uint16_t)(t_us % 1000u);
    c->last_us = t_us;
}

static void clock_advance(QlClock* c, uint32_t t_us) {
    int32_t d = ql_dt_us(t_us, c->last_us);
    if (d <= 0) return; /* the clock never runs backwards */
    c->last_us = t_us;
    uint32_t total = (uint32_t)c->rem_us + (uint32_t)d;
    c->ms += total / 1000u;
    c->rem_us = (uint16_t)(total % 1000u);
}

/* milliseconds from (ms0, rem0) to (ms1, rem1), rounded half up, 0 if negative */
static uint32_t ms_between(uint32_t ms0, uint16_t rem0, uint32_t ms1, uint16_t rem1) {
    int32_t dm = (int32_t)(ms1 - ms0);
    int32_t dr = (int32_t)rem1 - (int32_t)rem0;
    if (dr < 0) {
        dm -= 1;
        dr += 1000;
    }
    if (dm < 0) return 0;
    return (uint32_t)dm + (dr >= 500 ? 1u : 0u);
}

/* ------------------------------------------------------------------ receive */
static void emit_reply(QlFirmware* fw, const QlAckWire* a, uint8_t seq) {
    if (fw->reply_len + QL_ACK_FRAME_LEN > fw->reply_cap) {
        fw->reply_dropped++;
        return;
    }
    fw->reply_len += ql_v2_encode_ack(a, seq, fw->reply + fw->reply_len);
}

static void on_message(void* ctx, const QlMsg* m) {
    QlFirmware* fw = (QlFirmware*)ctx;
    uint32_t t = fw->t_rx_us;
    switch (m->id) {
        case QL_ID_HEARTBEAT:
            fw->last_heartbeat = m->u.hb;
            fw->last_heartbeat_seq = m->seq;
            fw->heartbeats++;
            return;
        case QL_ID_SETPOINT: {
            QlSetpoint sp;
            ql_setpoint_from_wire(&m->u.sp, m->seq, &sp);
            ql_ap_handle_setpoint(&fw->ap, t, &sp);
            return;
        }
        case QL_ID_COMMAND: {
            QlAckWire a = ql_ap_handle_command(&fw->ap, t, m->u.command_kind);
            if (fw->protocol == QL_PROTO_V2) emit_reply(fw, &a, m->seq);
            return;
        }
        default:
            fw->ap.unknown++;
    }
}

void ql_fw_init(QlFirmware* fw, const QlParams* p, uint8_t protocol, uint32_t t_boot_us,
                float telemetry_rate_hz, float heartbeat_rate_hz, uint32_t baud, float idle_chars) {
    memset(fw, 0, sizeof(*fw));
    fw->protocol = protocol == QL_PROTO_V1 ? QL_PROTO_V1 : QL_PROTO_V2;
    ql_ap_init(&fw->ap, p, t_boot_us);
    if (fw->protocol == QL_PROTO_V2) ql_v2_init(&fw->dec.v2, QL_ACCEPT_VEHICLE, on_message, fw);
    else ql_v1_init(&fw->dec.v1, on_message, fw);
    fw->tlm_period_us = (uint32_t)(1e6f / telemetry_rate_hz + 0.5f);
    fw->hb_period_us = (uint32_t)(1e6f / heartbeat_rate_hz + 0.5f);
    fw->next_tlm_us = fw->next_hb_us = t_boot_us;
    clock_start(&fw->clock, t_boot_us);
    fw->boot_ms = fw->clock.ms;
    fw->boot_rem_us = fw->clock.rem_us;
    fw->idle_us = idle_chars * 10.0f * 1e6f / (float)(baud ? baud : 1u);
}

void ql_fw_set_reset_cause(QlFirmware* fw, uint8_t cause) {
    fw->reset_cause = QL_RESET_VALID(cause) ? cause : (uint8_t)QL_RESET_POWER_ON;
}

void ql_fw_set_auth(QlFirmware* fw, const uint8_t key[QL_MAC_KEY_LEN], uint32_t floor) {
    if (fw->protocol != QL_PROTO_V2) return;
    ql_auth_init(&fw->auth, key, floor);
    ql_v2_set_auth(&fw->dec.v2, &fw->auth);
}

bool ql_fw_auth_from_record(QlFirmware* fw, const uint8_t rec[QL_AUTH_RECORD_LEN]) {
    uint8_t key[QL_MAC_KEY_LEN];
    uint32_t floor;
    if (fw->protocol != QL_PROTO_V2 || !ql_auth_record_parse(rec, key, &floor)) return false;
    ql_fw_set_auth(fw, key, floor);
    volatile uint8_t* k = key; /* clear the stack copy (a plain memset may be optimised away) */
    for (uint8_t i = 0; i < QL_MAC_KEY_LEN; i++) k[i] = 0;
    return true;
}

const QlCounters* ql_fw_counters(const QlFirmware* fw) {
    return fw->protocol == QL_PROTO_V2 ? &fw->dec.v2.c : &fw->dec.v1.c;
}

static uint16_t pending(const QlFirmware* fw) {
    return fw->protocol == QL_PROTO_V2 ? ql_v2_pending(&fw->dec.v2) : ql_v1_pending(&fw->dec.v1);
}

size_t ql_fw_receive(QlFirmware* fw, uint32_t t_us, const uint8_t* data, size_t n, uint8_t* out, size_t cap) {
    bool flush = false;
    if (n) {
        fw->has_last_rx = true;
        fw->last_rx_us = t_us;
    } else if (!fw->has_last_rx || (float)ql_dt_us(t_us, fw->last_rx_us) < fw->idle_us || !pending(fw)) {
        return 0;
    } else {
        fw->has_last_rx = false;
        flush = true;
    }
    fw->t_rx_us = t_us;
    fw->reply = out;
    fw->reply_cap = out ? cap : 0;
    fw->reply_len = 0;
    if (fw->protocol == QL_PROTO_V2) {
        ql_v2_feed(&fw->dec.v2, data, n);
        if (flush) ql_v2_flush(&fw->dec.v2);
    } else {
        ql_v1_feed(&fw->dec.v1, data, n);
        if (flush) ql_v1_flush(&fw->dec.v1);
    }
    fw->reply = 0;
    return fw->reply_len;
}

/* ------------------------------------------------------------------ telemetry */
/* groundstation/protocol/telemetry.py TelemetryBuilder: the change in loop count over the
 * change in time since the previous telemetry (0 before the second; kept if time stood still). */
static float loop_rate(QlFirmware* fw, uint32_t t_us, uint32_t loops) {
    if (fw->tlm_has_prev) {
        int32_t dt = ql_dt_us(t_us, fw->tlm_prev_t_us);
        if (dt > 0) fw->tlm_rate_hz = (float)(int32_t)(loops - fw->tlm_prev_loops) / ((float)dt * QL_US_TO_S);
    }
    fw->tlm_has_prev = true;
    fw->tlm_prev_t_us = t_us;
    fw->tlm_prev_loops = loops;
    return fw->tlm_rate_hz > 0.0f ? fw->tlm_rate_hz : 0.0f;
}

/* Round-half-up quantisation of a value already known to be finite and bounded well inside
 * int32 (every telemetry field is: wrapped or clamped angles, clipped gyro rates, pulses,
 * times): no float comparisons, the clamp is done on the integer. */
static int32_t q_bounded(float x, float scale, int32_t lo, int32_t hi) {
    if (!(x > -1e8f && x < 1e8f)) return x > 0.0f ? hi : lo; /* NaN -> lo, as ql_q_clamped */
    int32_t q = (int32_t)floorf(x * scale + 0.5f);
    return q < lo ? lo : (q > hi ? hi : q);
}

static void capture_telemetry(QlFirmware* fw, uint32_t t_us) {
    QlOutgoing* o = &fw->out;
    ql_ap_status(&fw->ap, t_us, &o->s);
    const QlCounters* c = ql_fw_counters(fw);
    o->frames_ok = c->frames_ok;
    o->frames_bad = ql_frames_bad(c);
    o->bytes_skipped = c->bytes_skipped;
    o->t_us = t_us;
}

/* The loop-rate window and the ms clock advance here, at encode time, in capture order. */
static void encode_telemetry(QlFirmware* fw, QlTelemetryWire* t) {
    QlOutgoing* o = &fw->out;
    const QlStatus* s = &o->s;
    const uint8_t n_rotors = fw->ap.p->n_rotors;
    o->loop_rate_hz = loop_rate(fw, o->t_us, s->loop_count);
    clock_advance(&fw->clock, o->t_us);
    o->t_ms = fw->clock.ms + (fw->clock.rem_us >= 500 ? 1u : 0u);
    t->t_ms = o->t_ms;
    t->mode = s->mode;
    t->flags = (uint8_t)((s->led_on ? QL_FLAG_LED : 0) | (s->armed ? QL_FLAG_ARMED : 0) |
                         ((fw->reset_cause << QL_FLAG_RESET_SHIFT) & QL_FLAG_RESET_MASK));
    t->failsafe = s->failsafe;
    t->cal_remaining_10ms = (uint16_t)q_bounded(s->calibration_remaining_s, (float)QL_CAL_REMAINING_PER_S, 0, 0xFFFF);
    t->roll_cdeg = ql_q_wrapped_angle(s->attitude[0], QL_CDEG);
    t->pitch_cdeg = (int16_t)q_bounded(s->attitude[1], QL_DEG_PER_RAD * (float)QL_CDEG, -QL_TILT_LIMIT_CDEG,
                                       QL_TILT_LIMIT_CDEG);
    t->yaw_cdeg = ql_q_wrapped_angle(s->attitude[2], QL_CDEG);
    int16_t* r[3] = {&t->p_ddeg_s, &t->q_ddeg_s, &t->r_ddeg_s};
    for (uint8_t i = 0; i < 3; i++)
        *r[i] = (int16_t)q_bounded(s->rates[i], QL_DEG_PER_RAD * (float)QL_DDEG_S, -32767, 32767);
    for (uint8_t k = 0; k < 4; k++) {
        float pulse = k < n_rotors && k < QL_MAX_ROTORS ? s->pulses_us[k] : 0.0f;
        t->pulses_dus[k] = (uint16_t)q_bounded(pulse, (float)QL_DUS, 0, QL_PULSE_MAX_DUS);
    }
    t->loop_rate_dhz = (uint16_t)q_bounded(o->loop_rate_hz, (float)QL_LOOP_RATE_PER_HZ, 0, 0xFFFF);
    t->frames_good = (uint16_t)o->frames_ok;
    t->frames_bad = (uint16_t)o->frames_bad;
    t->bytes_skipped = (uint16_t)o->bytes_skipped;
    t->last_seq = 0;
    t->last_seq_age_ms = 0;
    if (s->has_seq) {
        t->flags |= QL_FLAG_HAS_SEQ;
        t->last_seq = s->last_seq;
        int32_t age = ql_dt_us(o->t_us, s->last_seq_t_us);
        t->last_seq_age_ms = age <= 0 ? 0 : (age >= 65535500 ? 0xFFFF : (uint16_t)((age + 500) / 1000));
    }
}

void ql_fw_telemetry(QlFirmware* fw, uint32_t t_us, QlTelemetryWire* t) {
    capture_telemetry(fw, t_us);
    encode_telemetry(fw, t);
}

bool ql_fw_outgoing_capture(QlFirmware* fw, uint32_t t_us) {
    QlOutgoing* o = &fw->out;
    if (fw->protocol != QL_PROTO_V2) return false;
    if (ql_dt_us(t_us, fw->next_tlm_us) >= 0) {
        fw->next_tlm_us += fw->tlm_period_us;
        if (ql_dt_us(fw->next_tlm_us, t_us) <= 0) fw->next_tlm_us = t_us + fw->tlm_period_us; /* a stall: skip */
        capture_telemetry(fw, t_us);
        o->tlm = true;
        o->tlm_seq = (uint8_t)fw->tlm_seq++;
    }
    if (ql_dt_us(t_us, fw->next_hb_us) >= 0) {
        fw->next_hb_us += fw->hb_period_us;
        if (ql_dt_us(fw->next_hb_us, t_us) < 0) fw->next_hb_us = t_us;
        o->hb_t_us = t_us;
        o->hb = true;
        o->hb_seq = (uint8_t)fw->hb_seq++;
    }
    return o->tlm || o->hb;
}

size_t ql_fw_outgoing_encode(QlFirmware* fw, uint8_t* out) {
    QlOutgoing* o = &fw->out;
    size_t len = 0;
    if (o->tlm) {
        QlTelemetryWire tw;
        encode_telemetry(fw, &tw);
        len += ql_v2_encode_telemetry(&tw, o->tlm_seq, out + len);
        o->tlm = false;
    }
    if (o->hb) {
        QlHeartbeatWire hb;
        clock_advance(&fw->clock, o->hb_t_us);
        hb.uptime_ms = ms_between(fw->boot_ms, fw->boot_rem_us, fw->clock.ms, fw->clock.rem_us);
        hb.version = QL_PROTOCOL_VERSION;
        len += ql_v2_encode_heartbeat(&hb, o->hb_seq, out + len);
        o->hb = false;
    }
    return len;
}

size_t ql_fw_outgoing(QlFirmware* fw, uint32_t t_us, uint8_t* out) {
    ql_fw_outgoing_capture(fw, t_us);
    return ql_fw_outgoing_encode(fw, out);
}
