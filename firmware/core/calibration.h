/* Level calibration (the twin's Calibration): after the settling delay, average raw
 * (roll, pitch, p, q, r) over a window; the means become offsets and gyro biases. */
#ifndef QL_CALIBRATION_H
#define QL_CALIBRATION_H

#include <stdint.h>

struct QlCalibration {
    uint32_t start_us;
    uint32_t window_us;
    float sum[5];
    uint32_t n;
    float angle_offsets[2]; /* (roll, pitch) [rad] */
    float gyro_biases[3];   /* (p, q, r) [rad/s] */
};

void ql_cal_init(QlCalibration* c, uint32_t start_us, uint32_t window_us);
void ql_cal_restart(QlCalibration* c, uint32_t start_us); /* old results stay until it closes */
float ql_cal_remaining_s(const QlCalibration* c, uint32_t t_us);
/* Offer one raw sample; true once the window has closed and the results are set. */
bool ql_cal_add(QlCalibration* c, uint32_t t_us, const float raw[5]);

#endif
