/* Protocol v1: the thesis's 9-byte set-point packet (reference: groundstation/protocol/v1.py).
 *
 * A sliding 9-byte window: a window ending in 0xFF whose fields are all in range is a
 * set point (then the window empties); otherwise the oldest byte slides out. No checksum.
 * Set points are delivered as QL_ID_SETPOINT messages in v2 units (cdeg, 0.1 us), seq 0.
 */
#ifndef QL_V1_H
#define QL_V1_H

#include <stddef.h>
#include <stdint.h>
#include "wire.h"

struct QlV1Decoder {
    uint8_t win[QL_V1_FRAME_LEN];
    uint8_t n;
    QlCounters c;
    QlMsgSink sink;
    void* ctx;
};

void ql_v1_init(QlV1Decoder* d, QlMsgSink sink, void* ctx);
void ql_v1_reset(QlV1Decoder* d);
void ql_v1_feed(QlV1Decoder* d, const uint8_t* data, size_t n);
void ql_v1_flush(QlV1Decoder* d);
static inline uint16_t ql_v1_pending(const QlV1Decoder* d) { return d->n; }

#endif
