#include "v1.h"

#include <string.h>

static_assert(ql_streq(QL_V1_LAYOUT, "<bbhHhB"), "v1 layout changed: update v1.cpp");

void ql_v1_init(QlV1Decoder* d, QlMsgSink sink, void* ctx) {
    memset(d, 0, sizeof(*d));
    d->sink = sink;
    d->ctx = ctx;
}

void ql_v1_reset(QlV1Decoder* d) { d->n = 0; }

void ql_v1_flush(QlV1Decoder* d) {
    if (d->n) {
        d->c.bytes_skipped += d->n;
        d->c.truncated++;
        d->n = 0;
    }
}

static bool in_range(int v, int lo, int hi) { return lo <= v && v <= hi; }

void ql_v1_feed(QlV1Decoder* d, const uint8_t* data, size_t n) {
    uint8_t* w = d->win;
    for (size_t i = 0; i < n; i++) {
        uint8_t b = data[i];
        d->c.bytes_in++;
        if (d->n == QL_V1_FRAME_LEN) { /* slide: drop the oldest byte */
            memmove(w, w + 1, QL_V1_FRAME_LEN - 1);
            d->n = QL_V1_FRAME_LEN - 1;
            d->c.bytes_skipped++;
        }
        w[d->n++] = b;
        if (d->n != QL_V1_FRAME_LEN || b != QL_V1_END_BYTE) continue;
        int roll = (int8_t)w[0], pitch = (int8_t)w[1];
        int yaw = ql_get_i16(w + 2), thrust = ql_get_u16(w + 4), yaw_m = ql_get_i16(w + 6);
        const int tl = QL_V1_TILT_LIMIT_DEG, yl = QL_V1_YAW_LIMIT_DEG;
        if (in_range(roll, -tl, tl) && in_range(pitch, -tl, tl) && in_range(yaw, -yl, yl) &&
            in_range(thrust, QL_V1_THRUST_MIN_US, QL_V1_THRUST_MAX_US) && in_range(yaw_m, -yl, yl)) {
            QlMsg m;
            m.id = QL_ID_SETPOINT;
            m.seq = 0;
            m.u.sp.roll_cdeg = (int16_t)(roll * QL_CDEG);
            m.u.sp.pitch_cdeg = (int16_t)(pitch * QL_CDEG);
            m.u.sp.yaw_cdeg = (int16_t)(yaw * QL_CDEG);
            m.u.sp.thrust_dus = (uint16_t)(thrust * QL_DUS);
            m.u.sp.yaw_mocap_cdeg = (int16_t)(yaw_m * QL_CDEG);
            d->c.frames_ok++;
            d->n = 0;
            if (d->sink) d->sink(d->ctx, &m);
        } else {
            d->c.implausible++;
        }
    }
}
