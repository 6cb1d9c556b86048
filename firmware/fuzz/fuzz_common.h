/* Shared by the libFuzzer targets (firmware/fuzz/README.md): a byte reader over the input,
 * the time and IMU encodings of the loop targets, the flight parameters, and FUZZ_CHECK,
 * which prints the broken invariant and aborts (libFuzzer then saves the input as a crash).
 *
 * Host only (clang -fsanitize=fuzzer,address,undefined); never built for the AVR.
 */
#ifndef QL_FUZZ_COMMON_H
#define QL_FUZZ_COMMON_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "params.h"
#include "ql_params_gen.h"

#define FUZZ_CHECK(cond, ...)                                                        \
    do {                                                                             \
        if (!(cond)) {                                                               \
            fprintf(stderr, "INVARIANT BROKEN %s:%d: %s: ", __FILE__, __LINE__, #cond); \
            fprintf(stderr, __VA_ARGS__);                                            \
            fputc('\n', stderr);                                                     \
            abort();                                                                 \
        }                                                                            \
    } while (0)

/* QL_FUZZ_TRACE=1 in the environment: the loop targets print each call (for triage). */
static inline bool fuzz_trace() {
    static int on = -1;
    if (on < 0) on = getenv("QL_FUZZ_TRACE") != NULL;
    return on != 0;
}
#define FUZZ_TRACE(...)                                  \
    do {                                                 \
        if (fuzz_trace()) fprintf(stderr, __VA_ARGS__);  \
    } while (0)

/* Reads the fuzz input front to back; past its end every read is 0 and done() is true. */
struct FuzzReader {
    const uint8_t* p;
    size_t n, i;
    bool done() const { return i >= n; }
    uint8_t u8() { return i < n ? p[i++] : 0; }
    uint16_t u16() {
        uint16_t lo = u8();
        return (uint16_t)(lo | (uint16_t)(u8() << 8));
    }
    /* up to want bytes of the input, in place; *got says how many */
    const uint8_t* bytes(size_t want, size_t* got) {
        size_t k = n - i < want ? n - i : want;
        const uint8_t* q = p + i;
        i += k;
        *got = k;
        return q;
    }
};

/* The flight parameters (HORC250) with the calibration delay chosen by the input: the
 * flight's 40 s would make the fuzzer spend its time waiting. */
static inline QlParams fuzz_params(uint8_t delay_choice) {
    QlParams p = QL_PARAMS_HORC250;
    static const float delays_s[4] = {0.0f, 0.05f, 2.0f, 40.0f};
    p.calibration_delay_s = delays_s[delay_choice & 3];
    return p;
}

/* Boot times on the uint32 micros() clock: 0, just before the sign flip of a signed
 * difference, just before the wrap, and 1 s after it. */
static inline uint32_t fuzz_boot_us(uint8_t choice) {
    static const uint32_t t[4] = {0u, 0x7FFFFFFFu - 3000000u, 0xFFFFFFFFu - 3000000u, 1000000u};
    return t[choice & 3];
}

/* Time to the next loop iteration. b < 0xF0: b * 100 us (0 .. 23.9 ms; the watchdog resets a
 * loop stalled for 64 ms). b >= 0xF0: 2^(b - 0xE0) us (65 ms .. 17.9 min, 0xFF as 0xFE),
 * allowed only while disarmed (`long_ok`), where it stands for that much time of ordinary
 * disarmed loops (the link-loss clocks only run while armed); armed, it is clamped to
 * 23.9 ms. Each gap stays below 2^31 us, the span the core's wrap-safe comparisons promise;
 * several gaps together go past it, as a board left on for long does. */
static inline uint32_t fuzz_dt_us(uint8_t b, bool long_ok) {
    if (b < 0xF0) return (uint32_t)b * 100u;
    if (!long_ok) return 0xEFu * 100u;
    return (uint32_t)1u << (b == 0xFF ? 30 : b - 0xE0);
}

#include "autopilot.h"

/* An IMU sample from 4 input bytes: [kind][a][b][c].
 * kind & 3 == 0: level-ish, roll = a * 4 mrad, pitch = b * 4 mrad, p = q = r = c * 10 mrad/s,
 *                with sin/cos (has_trig, as the board's estimator passes them);
 *             1: the same without sin/cos;
 *             2: hostile values from a table (NaN, infinities, huge, wrap edges) per field;
 *             3: the raw bits of a float for roll and pitch (a b c a / b c a b), rates c. */
static inline float fuzz_special(uint8_t k) {
    static const float t[16] = {NAN, INFINITY, -INFINITY, 1e30f, -1e30f, 3.14159265f, -3.14159265f,
                                1.5707964f, -1.5707964f, 7.0f, -7.0f, 1e-38f, 0.0f, -0.0f, 100.0f, -100.0f};
    return t[k & 15];
}

static inline QlImuSample fuzz_imu(FuzzReader* r) {
    uint8_t kind = r->u8(), a = r->u8(), b = r->u8(), c = r->u8();
    QlImuSample s;
    memset(&s, 0, sizeof s);
    switch (kind & 3) {
        case 0:
        case 1:
            s.roll = (float)(int8_t)a * 0.004f;
            s.pitch = (float)(int8_t)b * 0.004f;
            s.p = s.q = s.r = (float)(int8_t)c * 0.01f;
            s.yaw = 0.1f;
            break;
        case 2:
            s.roll = fuzz_special(a);
            s.pitch = fuzz_special(a >> 4);
            s.yaw = fuzz_special(b);
            s.p = fuzz_special(b >> 4);
            s.q = fuzz_special(c);
            s.r = fuzz_special(c >> 4);
            break;
        default: {
            uint32_t u = (uint32_t)a | ((uint32_t)b << 8) | ((uint32_t)c << 16) | ((uint32_t)a << 24);
            uint32_t v = (uint32_t)b | ((uint32_t)c << 8) | ((uint32_t)a << 16) | ((uint32_t)b << 24);
            memcpy(&s.roll, &u, 4);
            memcpy(&s.pitch, &v, 4);
            s.p = s.q = s.r = (float)(int8_t)c * 0.05f;
            s.yaw = -0.2f;
        }
    }
    if ((kind & 3) == 0) {
        s.has_trig = true;
        s.sin_roll = sinf(s.roll);
        s.cos_roll = cosf(s.roll);
        s.sin_pitch = sinf(s.pitch);
        s.cos_pitch = cosf(s.pitch);
    }
    return s;
}

#endif
