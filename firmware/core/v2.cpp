#include "v2.h"

#include <string.h>
#include "crc16.h"

/* The layouts implemented below; must equal the reference's (generated) struct formats. */
static_assert(ql_streq(QL_LAYOUT_SETPOINT, "<hhhHh"), "setpoint layout changed: update v2.cpp");
static_assert(ql_streq(QL_LAYOUT_COMMAND, "<B"), "command layout changed: update v2.cpp");
static_assert(ql_streq(QL_LAYOUT_ACK, "<BBB"), "ack layout changed: update v2.cpp");
static_assert(ql_streq(QL_LAYOUT_HEARTBEAT, "<IB"), "heartbeat layout changed: update v2.cpp");
static_assert(ql_streq(QL_LAYOUT_TELEMETRY, "<IBBBH3h3h4HH3HBH"), "telemetry layout changed: update v2.cpp");
static_assert(QL_MAX_FRAME <= 255, "frame lengths are uint8_t");

int ql_v2_payload_len(uint8_t id) {
    switch (id) {
        case QL_ID_SETPOINT: return QL_LEN_SETPOINT;
        case QL_ID_COMMAND: return QL_LEN_COMMAND;
        case QL_ID_ACK: return QL_LEN_ACK;
        case QL_ID_HEARTBEAT: return QL_LEN_HEARTBEAT;
        case QL_ID_TELEMETRY: return QL_LEN_TELEMETRY;
        default: return -1;
    }
}

void ql_v2_init(QlV2Decoder* d, uint32_t accept_mask, QlMsgSink sink, void* ctx) {
    memset(d, 0, sizeof(*d));
    d->accept = accept_mask;
    d->sink = sink;
    d->ctx = ctx;
    d->state = QL_V2_HUNT;
}

void ql_v2_set_auth(QlV2Decoder* d, QlAuthRx* auth) { d->auth = auth; }

/* Length of a known id's payload, authenticated ids (with auth on) included; or -1. */
static int expected_len(const QlV2Decoder* d, uint8_t id) {
    if (!d->auth || !(id & QL_AUTH_FLAG)) return ql_v2_payload_len(id);
    int n = ql_v2_payload_len((uint8_t)(id & ~QL_AUTH_FLAG));
    return n < 0 ? -1 : n + QL_AUTH_LEN;
}

void ql_v2_reset(QlV2Decoder* d) {
    d->n = d->ri = d->rn = 0;
    d->state = QL_V2_HUNT;
}

uint16_t ql_v2_pending(const QlV2Decoder* d) { return (uint16_t)(d->n + d->rn - d->ri); }

static inline bool angle_ok(int16_t v, int16_t limit) { return -limit <= v && v <= limit; }

/* decode_payload: false if a field is outside its wire range ("implausible"). */
static bool decode_payload(uint8_t id, const uint8_t* p, QlMsg* m) {
    switch (id) {
        case QL_ID_SETPOINT: {
            QlSetpointWire* s = &m->u.sp;
            s->roll_cdeg = ql_get_i16(p);
            s->pitch_cdeg = ql_get_i16(p + 2);
            s->yaw_cdeg = ql_get_i16(p + 4);
            s->thrust_dus = ql_get_u16(p + 6);
            s->yaw_mocap_cdeg = ql_get_i16(p + 8);
            return angle_ok(s->roll_cdeg, QL_TILT_LIMIT_CDEG) && angle_ok(s->pitch_cdeg, QL_TILT_LIMIT_CDEG) &&
                   angle_ok(s->yaw_cdeg, QL_YAW_LIMIT_CDEG) && angle_ok(s->yaw_mocap_cdeg, QL_YAW_LIMIT_CDEG) &&
                   QL_THRUST_MIN_DUS <= s->thrust_dus && s->thrust_dus <= QL_THRUST_MAX_DUS;
        }
        case QL_ID_COMMAND:
            m->u.command_kind = p[0];
            return QL_CMD_VALID(p[0]);
        case QL_ID_ACK:
            m->u.ack.kind = p[0];
            m->u.ack.accepted = p[1];
            m->u.ack.reason = p[2];
            return QL_CMD_VALID(p[0]) && p[1] <= 1 && QL_ACK_VALID(p[2]);
        case QL_ID_HEARTBEAT:
            m->u.hb.uptime_ms = ql_get_u32(p);
            m->u.hb.version = p[4];
            return true;
        case QL_ID_TELEMETRY: {
            QlTelemetryWire* t = &m->u.tlm;
            t->t_ms = ql_get_u32(p);
            t->mode = p[4];
            t->flags = p[5];
            t->failsafe = p[6];
            t->cal_remaining_10ms = ql_get_u16(p + 7);
            t->roll_cdeg = ql_get_i16(p + 9);
            t->pitch_cdeg = ql_get_i16(p + 11);
            t->yaw_cdeg = ql_get_i16(p + 13);
            t->p_ddeg_s = ql_get_i16(p + 15);
            t->q_ddeg_s = ql_get_i16(p + 17);
            t->r_ddeg_s = ql_get_i16(p + 19);
            uint16_t mx = 0;
            for (uint8_t i = 0; i < 4; i++) {
                t->pulses_dus[i] = ql_get_u16(p + 21 + 2 * i);
                if (t->pulses_dus[i] > mx) mx = t->pulses_dus[i];
            }
            t->loop_rate_dhz = ql_get_u16(p + 29);
            t->frames_good = ql_get_u16(p + 31);
            t->frames_bad = ql_get_u16(p + 33);
            t->bytes_skipped = ql_get_u16(p + 35);
            t->last_seq = p[37];
            t->last_seq_age_ms = ql_get_u16(p + 38);
            return QL_MODE_VALID(t->mode) && QL_FS_VALID(t->failsafe) && !(t->flags & ~QL_FLAGS_KNOWN) &&
                   angle_ok(t->roll_cdeg, QL_YAW_LIMIT_CDEG) && angle_ok(t->pitch_cdeg, QL_TILT_LIMIT_CDEG) &&
                   angle_ok(t->yaw_cdeg, QL_YAW_LIMIT_CDEG) && mx <= QL_PULSE_MAX_DUS &&
                   !(!(t->flags & QL_FLAG_HAS_SEQ) && (t->last_seq || t->last_seq_age_ms));
        }
        default:
            return false;
    }
}

/* Skip the candidate's sync byte; re-scan the bytes after it, then the unread replay. */
static void reject(QlV2Decoder* d) {
    uint8_t head = (uint8_t)(d->n - 1);
    uint8_t tail = (uint8_t)(d->rn - d->ri);
    /* the unread replay may overlap its destination: move it first, then the frame bytes */
    memmove(d->replay + head, d->replay + d->ri, tail);
    memcpy(d->replay, d->frame + 1, head);
    d->ri = 0;
    d->rn = (uint8_t)(head + tail);
    d->n = 0;
    d->c.bytes_skipped++;
    d->state = QL_V2_HUNT;
}

static void complete(QlV2Decoder* d) {
    const uint8_t* f = d->frame;
    uint8_t n = d->n;
    uint16_t crc = ql_crc16(f + 1, (size_t)(n - 3));
    if (crc != ql_get_u16(f + n - 2)) {
        d->c.bad_crc++;
        reject(d);
        return;
    }
    uint8_t id = f[2];
    d->n = 0;
    d->state = QL_V2_HUNT;
    bool sealed = d->auth && (id & QL_AUTH_FLAG);
    if (sealed) id = (uint8_t)(id & ~QL_AUTH_FLAG);
    if (ql_v2_payload_len(id) < 0) {
        d->c.unknown_id++;
        return;
    }
    if (id >= 32 || !(d->accept & ((uint32_t)1 << id))) {
        d->c.unexpected_id++;
        return;
    }
    if (d->auth) { /* auth.h: unauthenticated, forged and stale frames are counted, dropped */
        uint8_t v = sealed ? ql_auth_check(d->auth, f, n) : (uint8_t)0xFF;
        if (v != QL_AUTH_OK) {
            if (v == QL_AUTH_BAD_TAG) d->c.auth_bad++;
            else if (v == QL_AUTH_STALE) d->c.auth_stale++;
            else d->c.auth_missing++;
            return;
        }
    }
    QlMsg m;
    m.id = id;
    m.seq = f[3];
    if (!decode_payload(id, f + 4, &m)) {
        d->c.implausible++;
        return;
    }
    d->c.frames_ok++;
    if (d->sink) d->sink(d->ctx, &m);
}

static void step(QlV2Decoder* d, uint8_t b) {
    uint8_t st = d->state;
    if (st == QL_V2_HUNT) {
        if (b == QL_SYNC) {
            d->frame[0] = b;
            d->n = 1;
            d->state = QL_V2_LEN;
        } else {
            d->c.bytes_skipped++;
        }
        return;
    }
    d->frame[d->n++] = b;
    if (st == QL_V2_LEN) {
        if (b > QL_MAX_PAYLOAD) {
            d->c.oversize++;
            reject(d);
            return;
        }
        d->total = (uint8_t)(QL_OVERHEAD + b);
        d->state = QL_V2_ID;
    } else if (st == QL_V2_ID) {
        int expected = expected_len(d, b);
        if (expected >= 0 && expected != d->frame[1]) {
            d->c.bad_length++;
            reject(d);
            return;
        }
        d->state = QL_V2_BODY;
    } else if (d->n == d->total) {
        complete(d);
    }
}

static void drain(QlV2Decoder* d) {
    while (d->ri < d->rn) step(d, d->replay[d->ri++]);
}

void ql_v2_feed_byte(QlV2Decoder* d, uint8_t b) {
    d->c.bytes_in++;
    step(d, b);
    if (d->ri < d->rn) drain(d);
}

/* Equivalent to ql_v2_feed_byte on each byte (the replay is always empty between bytes);
 * two shortcuts batch what the machine does anyway, as the reference's feed does: HUNT skips
 * to the next sync byte, BODY copies the bytes before a frame's last one. */
void ql_v2_feed(QlV2Decoder* d, const uint8_t* data, size_t n) {
    d->c.bytes_in += (uint32_t)n;
    size_t i = 0;
    while (i < n) {
        if (d->state == QL_V2_HUNT) {
            size_t j = i;
            while (j < n && data[j] != QL_SYNC) j++;
            d->c.bytes_skipped += (uint32_t)(j - i);
            i = j;
            if (i == n) break;
        } else if (d->state == QL_V2_BODY) {
            size_t want = (size_t)(d->total - d->n), have = n - i;
            size_t k = (want < have ? want : have) - 1;
            if (k > 0) {
                memcpy(d->frame + d->n, data + i, k);
                d->n = (uint8_t)(d->n + k);
                i += k;
            }
        }
        step(d, data[i++]);
        if (d->ri < d->rn) drain(d);
    }
}

void ql_v2_flush(QlV2Decoder* d) {
    while (d->state != QL_V2_HUNT) {
        d->c.truncated++;
        reject(d);
        drain(d);
    }
}

/* ------------------------------------------------------------------------------ encoding */
uint8_t ql_v2_build_frame(uint8_t id, uint8_t seq, const uint8_t* payload, uint8_t len, uint8_t* out) {
    out[0] = QL_SYNC;
    out[1] = len;
    out[2] = id;
    out[3] = seq;
    if (len) memcpy(out + 4, payload, len);
    ql_put_u16(out + 4 + len, ql_crc16(out + 1, (size_t)(3 + len)));
    return (uint8_t)(QL_OVERHEAD + len);
}

uint8_t ql_v2_encode_setpoint(const QlSetpointWire* s, uint8_t seq, uint8_t* out) {
    uint8_t p[QL_LEN_SETPOINT];
    ql_put_u16(p, (uint16_t)s->roll_cdeg);
    ql_put_u16(p + 2, (uint16_t)s->pitch_cdeg);
    ql_put_u16(p + 4, (uint16_t)s->yaw_cdeg);
    ql_put_u16(p + 6, s->thrust_dus);
    ql_put_u16(p + 8, (uint16_t)s->yaw_mocap_cdeg);
    return ql_v2_build_frame(QL_ID_SETPOINT, seq, p, sizeof p, out);
}

uint8_t ql_v2_encode_command(uint8_t kind, uint8_t seq, uint8_t* out) {
    return ql_v2_build_frame(QL_ID_COMMAND, seq, &kind, 1, out);
}

uint8_t ql_v2_encode_ack(const QlAckWire* a, uint8_t seq, uint8_t* out) {
    uint8_t p[QL_LEN_ACK] = {a->kind, a->accepted, a->reason};
    return ql_v2_build_frame(QL_ID_ACK, seq, p, sizeof p, out);
}

uint8_t ql_v2_encode_heartbeat(const QlHeartbeatWire* h, uint8_t seq, uint8_t* out) {
    uint8_t p[QL_LEN_HEARTBEAT];
    ql_put_u32(p, h->uptime_ms);
    p[4] = h->version;
    return ql_v2_build_frame(QL_ID_HEARTBEAT, seq, p, sizeof p, out);
}

uint8_t ql_v2_encode_telemetry(const QlTelemetryWire* t, uint8_t seq, uint8_t* out) {
    uint8_t p[QL_LEN_TELEMETRY];
    uint8_t* q = ql_put_u32(p, t->t_ms);
    *q++ = t->mode;
    *q++ = t->flags;
    *q++ = t->failsafe;
    q = ql_put_u16(q, t->cal_remaining_10ms);
    q = ql_put_u16(q, (uint16_t)t->roll_cdeg);
    q = ql_put_u16(q, (uint16_t)t->pitch_cdeg);
    q = ql_put_u16(q, (uint16_t)t->yaw_cdeg);
    q = ql_put_u16(q, (uint16_t)t->p_ddeg_s);
    q = ql_put_u16(q, (uint16_t)t->q_ddeg_s);
    q = ql_put_u16(q, (uint16_t)t->r_ddeg_s);
    for (uint8_t i = 0; i < 4; i++) q = ql_put_u16(q, t->pulses_dus[i]);
    q = ql_put_u16(q, t->loop_rate_dhz);
    q = ql_put_u16(q, t->frames_good);
    q = ql_put_u16(q, t->frames_bad);
    q = ql_put_u16(q, t->bytes_skipped);
    *q++ = t->last_seq;
    ql_put_u16(q, t->last_seq_age_ms);
    return ql_v2_build_frame(QL_ID_TELEMETRY, seq, p, sizeof p, out);
}
