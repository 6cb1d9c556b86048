/* Float helpers shared by the core (float only: AVR's double is 32-bit anyway).
 *
 * On the AVR every float operation is a library call: add ~146 cycles, mul ~160, div ~508,
 * compare ~76, sinf ~1700, atan2f ~2960, sqrtf ~510 (measured under simavr).
 */
#ifndef QL_MATH_H
#define QL_MATH_H

#include <math.h>
#include <stdint.h>

#define QL_PI 3.14159265358979f
#define QL_TWO_PI 6.28318530717959f
#define QL_INV_TWO_PI 0.159154943091895f
#define QL_RAD_PER_DEG 0.0174532925199433f
#define QL_DEG_PER_RAD 57.2957795130823f
#define QL_US_TO_S 1e-6f

/* Comparisons: plain IEEE operators (NaN compares false). Named so the twin's comparison
 * order reads the same here; integer-key tricks were tried and are slower with avr-gcc 5.4
 * (163 vs 76 cycles). */
static inline bool ql_lt(float a, float b) { return a < b; }
static inline bool ql_gt(float a, float b) { return a > b; }
static inline bool ql_le(float a, float b) { return a <= b; }
static inline bool ql_ge(float a, float b) { return a >= b; }
static inline bool ql_feq(float a, float b) { return a == b; }
static inline bool ql_isnan(float a) { return a != a; }
static inline bool ql_isfinite(float a) { return isfinite(a); }

/* the twin's _clamp(x, lim) = -lim if x < -lim else (lim if x > lim else x) */
static inline float ql_clampf(float x, float lim) { return ql_lt(x, -lim) ? -lim : (ql_gt(x, lim) ? lim : x); }
/* Python's min(a, b) / max(a, b) for the argument orders used here */
static inline float ql_minf(float a, float b) { return ql_lt(b, a) ? b : a; }
static inline float ql_maxf(float a, float b) { return ql_gt(b, a) ? b : a; }
static inline int ql_signf(float x) { return (int)ql_gt(x, 0.0f) - (int)ql_lt(x, 0.0f); }

/* Angle wrapped to [-pi, pi] (the twin's math.remainder(a, 2 pi), to float precision). */
static inline float ql_wrap_angle(float a) {
    if (ql_ge(a, -QL_PI) && ql_le(a, QL_PI)) return a;
    /* beyond 2^20 rad, n * 2 pi below loses a float's precision and r is not wrapped (found
     * by firmware/fuzz: roll 1e30 stayed -7.6e22 and overflowed the telemetry's int cast);
     * fmodf is exact at any magnitude, and below 2^20 nothing changes */
    if (!(fabsf(a) < 1048576.0f)) a = fmodf(a, QL_TWO_PI);
    float n = floorf(a * QL_INV_TWO_PI + 0.5f);
    float r = a - n * QL_TWO_PI;
    if (ql_gt(r, QL_PI)) r -= QL_TWO_PI;
    else if (ql_lt(r, -QL_PI)) r += QL_TWO_PI;
    return r;
}

/* x, or 0 if x is NaN or infinite (the twin's _finite). */
static inline float ql_finitef(float x) { return ql_isfinite(x) ? x : 0.0f; }

/* Wrap-safe time comparisons on a uint32 microsecond clock (valid for spans < 35 min). */
static inline int32_t ql_dt_us(uint32_t later, uint32_t earlier) { return (int32_t)(later - earlier); }

#endif
