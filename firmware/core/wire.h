/* Decoded messages and parser counters, as integers on the wire (units in the field names). */
#ifndef QL_WIRE_H
#define QL_WIRE_H

#include <stdint.h>
#include "ql_protocol_gen.h"

struct QlSetpointWire {
    int16_t roll_cdeg, pitch_cdeg, yaw_cdeg; /* v1: whole degrees times 100 */
    uint16_t thrust_dus;                      /* 0.1 us; v1: whole us times 10 */
    int16_t yaw_mocap_cdeg;
};

struct QlAckWire {
    uint8_t kind, accepted, reason;
};

struct QlHeartbeatWire {
    uint32_t uptime_ms;
    uint8_t version;
};

struct QlTelemetryWire {
    uint32_t t_ms;
    uint8_t mode, flags, failsafe;
    uint16_t cal_remaining_10ms;
    int16_t roll_cdeg, pitch_cdeg, yaw_cdeg;
    int16_t p_ddeg_s, q_ddeg_s, r_ddeg_s;
    uint16_t pulses_dus[4];
    uint16_t loop_rate_dhz;
    uint16_t frames_good, frames_bad, bytes_skipped;
    uint8_t last_seq;
    uint16_t last_seq_age_ms;
};

struct QlMsg {
    uint8_t id;
    uint8_t seq;
    union {
        QlSetpointWire sp;
        uint8_t command_kind;
        QlAckWire ack;
        QlHeartbeatWire hb;
        QlTelemetryWire tlm;
    } u;
};

/* What a streaming decoder saw (the twin's ParserCounters). */
struct QlCounters {
    uint32_t bytes_in, frames_ok, bytes_skipped, bad_crc, bad_length, oversize, unknown_id,
        unexpected_id, implausible, truncated;
    uint32_t auth_missing, auth_bad, auth_stale; /* auth.h, when on: unauthenticated, forged, stale */
};

static inline uint32_t ql_frames_bad(const QlCounters* c) {
    return c->bad_crc + c->bad_length + c->oversize + c->unknown_id + c->unexpected_id +
           c->implausible + c->truncated + c->auth_missing + c->auth_bad + c->auth_stale;
}

/* Called once per decoded message, in stream order. */
typedef void (*QlMsgSink)(void* ctx, const QlMsg* msg);

/* Little-endian field access. */
static inline uint16_t ql_get_u16(const uint8_t* p) { return (uint16_t)(p[0] | ((uint16_t)p[1] << 8)); }
static inline int16_t ql_get_i16(const uint8_t* p) { return (int16_t)ql_get_u16(p); }
static inline uint32_t ql_get_u32(const uint8_t* p) {
    return (uint32_t)ql_get_u16(p) | ((uint32_t)ql_get_u16(p + 2) << 16);
}
static inline uint8_t* ql_put_u16(uint8_t* p, uint16_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    return p + 2;
}
static inline uint8_t* ql_put_u32(uint8_t* p, uint32_t v) {
    ql_put_u16(p, (uint16_t)v);
    return ql_put_u16(p + 2, (uint16_t)(v >> 16));
}

/* Compile-time string equality, to pin the C layouts to the generated (Python) ones. */
static constexpr bool ql_streq(const char* a, const char* b) {
    return *a == *b && (*a == '\0' || ql_streq(a + 1, b + 1));
}

#endif
