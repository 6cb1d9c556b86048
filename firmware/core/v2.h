/* Protocol v2 (firmware/PROTOCOL.md; reference: groundstation/protocol/parser.py, v2.py).
 *
 * The decoder is the reference's byte-at-a-time state machine, byte for byte: two fixed
 * buffers of QL_MAX_FRAME bytes (the candidate frame and the bytes to re-scan after a
 * rejection), the same states, the same counters, the same resynchronisation. Decoded
 * messages go to a sink callback in stream order; feeding never fails.
 */
#ifndef QL_V2_H
#define QL_V2_H

#include <stddef.h>
#include <stdint.h>
#include "wire.h"
#include "auth.h"

enum QlV2State { QL_V2_HUNT = 0, QL_V2_LEN = 1, QL_V2_ID = 2, QL_V2_BODY = 3 };

struct QlV2Decoder {
    uint8_t frame[QL_MAX_FRAME];
    uint8_t replay[QL_MAX_FRAME];
    uint8_t n;      /* bytes in frame */
    uint8_t total;  /* expected frame length once LEN is known */
    uint8_t ri, rn; /* next replay byte, replay bytes held */
    uint8_t state;
    uint32_t accept; /* bit i set: message id i is taken (ids >= 32 never are) */
    QlCounters c;
    QlMsgSink sink;
    void* ctx;
    QlAuthRx* auth; /* authentication (auth.h): 0 = off, the default */
};

void ql_v2_init(QlV2Decoder* d, uint32_t accept_mask, QlMsgSink sink, void* ctx);
/* Require authenticated frames (auth.h) from now on; 0 turns it off. */
void ql_v2_set_auth(QlV2Decoder* d, QlAuthRx* auth);
void ql_v2_reset(QlV2Decoder* d); /* forget any partial frame; counters kept */
void ql_v2_feed(QlV2Decoder* d, const uint8_t* data, size_t n);
void ql_v2_feed_byte(QlV2Decoder* d, uint8_t b);
void ql_v2_flush(QlV2Decoder* d); /* link idle: abandon candidates (counted truncated) */
uint16_t ql_v2_pending(const QlV2Decoder* d);

/* Payload length of a known id, or -1. */
int ql_v2_payload_len(uint8_t id);

/* Frame building: `out` needs QL_OVERHEAD + payload bytes; returns the frame length. */
uint8_t ql_v2_build_frame(uint8_t id, uint8_t seq, const uint8_t* payload, uint8_t len, uint8_t* out);
uint8_t ql_v2_encode_setpoint(const QlSetpointWire* sp, uint8_t seq, uint8_t* out);
uint8_t ql_v2_encode_command(uint8_t kind, uint8_t seq, uint8_t* out);
uint8_t ql_v2_encode_ack(const QlAckWire* ack, uint8_t seq, uint8_t* out);
uint8_t ql_v2_encode_heartbeat(const QlHeartbeatWire* hb, uint8_t seq, uint8_t* out);
uint8_t ql_v2_encode_telemetry(const QlTelemetryWire* t, uint8_t seq, uint8_t* out);

#endif
