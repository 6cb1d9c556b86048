#include "estimator.h"

#include "qlmath.h"

/* atan2 to ~1e-5 rad (Abramowitz & Stegun 4.4.47 on [0, 1], octant reduction): 2,370 cycles
 * on the AVR against avr-libc's 2,920; the estimate's own noise is ~3e-3 rad. */
static float atan2_fast(float y, float x) {
    float ax = fabsf(x), ay = fabsf(y);
    bool swap = ay > ax;
    float den = swap ? ay : ax;
    if (den == 0.0f) return 0.0f;
    float z = (swap ? ax : ay) / den, z2 = z * z;
    float a = z * (0.9998660f + z2 * (-0.3302995f + z2 * (0.1801410f + z2 * (-0.0851330f + z2 * 0.0208351f))));
    if (swap) a = 0.5f * QL_PI - a;
    if (x < 0.0f) a = QL_PI - a;
    return y < 0.0f ? -a : a;
}

void ql_est_init(QlEstimator* e, float tau_s, float tau_flight_s) {
    e->v[0] = e->v[1] = 0.0f;
    e->v[2] = 1.0f;
    e->yaw = 0.0f;
    e->tau_s = tau_s;
    e->tau_flight_s = tau_flight_s;
    e->started = false;
    e->integrate_yaw = true;
    e->in_flight = false;
    for (uint8_t i = 0; i < 3; i++) e->gyro_bias_lsb[i] = 0.0f, e->still_sum[i] = 0;
    e->still_n = 0;
    e->dt_cached = -1.0f;
    e->keep[0] = e->keep[1] = 1.0f;
    e->ka[0] = e->ka[1] = e->kg_dt = 0.0f;
}

void ql_est_set_flight(QlEstimator* e, bool in_flight, const float gyro_bias_rad_s[3]) {
    e->in_flight = in_flight;
    const float per = 1.0f / QL_MPU_GYRO_RAD_S_PER_LSB;
    bool own = e->still_n >= QL_EST_STILL_MIN_N;
    for (uint8_t i = 0; i < 3; i++) {
        float b = own ? (float)e->still_sum[i] / (float)e->still_n : gyro_bias_rad_s[i] * per;
        e->gyro_bias_lsb[i] = in_flight ? b : 0.0f;
        e->still_sum[i] = 0;
    }
    e->still_n = 0;
}

void ql_est_update(QlEstimator* e, const int16_t raw[7], float dt, QlImuSample* out) {
    const float g = QL_MPU_ACCEL_LSB_PER_G, kg = QL_MPU_GYRO_RAD_S_PER_LSB;
    float* v = e->v;
    /* FRD: x = sensor y, y = sensor x, z = -sensor z */
    float f0 = (float)raw[1], f1 = (float)raw[0], f2 = -(float)raw[2];  /* [LSB] */
    float w0 = (float)raw[5], w1 = (float)raw[4], w2 = -(float)raw[6];  /* [LSB] */
    if (!e->in_flight) {
        int16_t g0 = raw[5], g1 = raw[4], g2 = (int16_t)-raw[6];
        const int16_t s = QL_EST_STILL_LSB;
        if (g0 < s && g0 > -s && g1 < s && g1 > -s && g2 < s && g2 > -s) {
            e->still_sum[0] += g0, e->still_sum[1] += g1, e->still_sum[2] += g2;
            e->still_n++;
        }
    }
    if (dt != e->dt_cached) { /* the loop's dt rarely changes: cache the gains */
        for (uint8_t i = 0; i < 2; i++) { /* [0] on the ground, [1] in flight */
            float tau = i ? e->tau_flight_s : e->tau_s;
            float k = tau > 0.0f ? dt / (tau + dt) : 0.0f;
            e->keep[i] = 1.0f - k;
            e->ka[i] = k * (-1.0f / g);
        }
        e->dt_cached = dt;
        e->kg_dt = kg * dt;
    }
    float ff = f0 * f0 + f1 * f1 + f2 * f2;
    const uint8_t m = e->in_flight ? 1 : 0;
    bool usable = e->ka[m] != 0.0f && ff > 0.64f * g * g && ff < 1.44f * g * g; /* 0.8 g .. 1.2 g */
    if (!e->started) {
        e->started = true;
        if (usable) {
            const float k = -1.0f / g;
            v[0] = f0 * k, v[1] = f1 * k, v[2] = f2 * k;
        }
    } else {
        const float* b = e->gyro_bias_lsb; /* zero on the ground */
        float wx = (w0 - b[0]) * e->kg_dt, wy = (w1 - b[1]) * e->kg_dt, wz = (w2 - b[2]) * e->kg_dt; /* [rad] */
        float nx = v[0] + (v[1] * wz - v[2] * wy);
        float ny = v[1] + (v[2] * wx - v[0] * wz);
        float nz = v[2] + (v[0] * wy - v[1] * wx);
        if (usable) { /* v <- (1 - k) v + k (-f / g) */
            float keep = e->keep[m], ka = e->ka[m];
            nx = nx * keep + f0 * ka;
            ny = ny * keep + f1 * ka;
            nz = nz * keep + f2 * ka;
        }
        v[0] = nx, v[1] = ny, v[2] = nz;
    }
    float yz2 = v[1] * v[1] + v[2] * v[2];
    float v2 = yz2 + v[0] * v[0];
    if (v2 < 0.81f || v2 > 1.21f) { /* keep |v| near 1 (rare: long stretches without accel) */
        float s = 1.0f / sqrtf(v2);
        v[0] *= s, v[1] *= s, v[2] *= s;
        yz2 *= s * s;
        v2 *= s * s;
    }
    float yz = sqrtf(yz2);
    float sr = 0.0f, cr = 1.0f;
    if (yz > 1e-6f) {
        float inv = 1.0f / yz;
        sr = v[1] * inv, cr = v[2] * inv;
    }
    float inv_v = 1.0f / sqrtf(v2);
    float sp = -v[0] * inv_v, cp = yz * inv_v;
    out->p = w0 * kg, out->q = w1 * kg, out->r = w2 * kg;
    if (e->integrate_yaw) e->yaw += (out->q * sr + out->r * cr) / ql_maxf(cp, 0.05f) * dt;
    out->roll = atan2_fast(v[1], v[2]);
    out->pitch = atan2_fast(-v[0], yz);
    out->yaw = e->yaw;
    out->has_trig = true;
    out->sin_roll = sr, out->cos_roll = cr, out->sin_pitch = sp, out->cos_pitch = cp;
}
