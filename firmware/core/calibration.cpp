#include "calibration.h"

#include "qlmath.h"

void ql_cal_init(QlCalibration* c, uint32_t start_us, uint32_t window_us) {
    c->window_us = window_us ? window_us : 1u; /* an empty window would never close */
    c->angle_offsets[0] = c->angle_offsets[1] = 0.0f;
    c->gyro_biases[0] = c->gyro_biases[1] = c->gyro_biases[2] = 0.0f;
    ql_cal_restart(c, start_us);
}

void ql_cal_restart(QlCalibration* c, uint32_t start_us) {
    c->start_us = start_us;
    for (uint8_t i = 0; i < 5; i++) c->sum[i] = 0.0f;
    c->n = 0;
}

float ql_cal_remaining_s(const QlCalibration* c, uint32_t t_us) {
    int32_t left = ql_dt_us(c->start_us + c->window_us, t_us);
    return left > 0 ? (float)left * QL_US_TO_S : 0.0f;
}

bool ql_cal_add(QlCalibration* c, uint32_t t_us, const float raw[5]) {
    if (ql_dt_us(t_us, c->start_us) < 0) return false;
    if (ql_dt_us(t_us, c->start_us + c->window_us) < 0) {
        for (uint8_t i = 0; i < 5; i++) c->sum[i] += raw[i];
        c->n++;
        return false;
    }
    if (c->n == 0) { /* no samples fell in the window: open a new one now */
        ql_cal_restart(c, t_us);
        return ql_cal_add(c, t_us, raw);
    }
    float n = (float)c->n;
    c->angle_offsets[0] = c->sum[0] / n;
    c->angle_offsets[1] = c->sum[1] / n;
    for (uint8_t i = 0; i < 3; i++) c->gyro_biases[i] = c->sum[2 + i] / n;
    return true;
}
