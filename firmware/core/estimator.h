/* Attitude estimation in firmware (chosen over the MPU-6000's DMP; see firmware/README.md).
 *
 * A complementary filter on the gravity direction in the body frame, v (FRD, "down"; v =
 * (0, 0, 1) at level): propagated with the gyros, v' = v x w (exact kinematics of a vector
 * fixed in the world, explicit Euler step), and, on the ground, pulled towards the
 * accelerometer's -f/g with time constant tau while |f| is within 0.8-1.2 g. Roll =
 * atan2(v_y, v_z), pitch = atan2(-v_x, |v_yz|) (a polynomial atan2, 1e-5 rad); their sines and
 * cosines come from v algebraically (no sinf/cosf) and go to the autopilot with the sample.
 * Yaw integrates the Euler yaw rate (q sin r + r cos r) / cos p from the gyros only (no
 * magnetometer); the autopilot uses it only until the first setpoint brings a mocap yaw, so
 * the board may switch it off then (integrate_yaw).
 *
 * In flight (ql_est_set_flight: armed) the gyros alone propagate v, less their biases, and the
 * accelerometer is not used (tau_flight_s <= 0, the default). A multirotor's accelerometer
 * reads the specific force of thrust and rotor drag, along body z whatever the tilt, so any
 * correction pulls the estimate towards level during a manoeuvre. Found by the ELF under
 * simavr: with the ground filter in flight the estimate was 0.80 of the truth at tilts over
 * 3 deg and point-to-point overshot 35 %; a slow correction in flight (tau_flight_s 10-20 s)
 * still left 3.6-4.2 cm of steady error against 2.1 cm without. The biases are the mean of
 * the still samples on the ground since boot or the last landing (~8,000 in the thesis's
 * 40 s: ~6e-5 rad/s left of the IMU model's noise, 0.2 deg of drift a minute); the
 * calibration's 1 s window would leave 3.5e-4 rad/s (1.2 deg a minute, measured on the
 * flight ELF). The error the ground filter carried at arming (gyro bias x tau) is frozen, and
 * it is the one the calibration measured into its angle offsets, so they still cancel it.
 * Disarmed again, the accelerometer re-levels v with tau.
 *
 * Input is the MPU-6000's raw words; the scale factors are folded into the filter's
 * constants (one multiplication per axis less than converting to SI first). Output is what
 * the twin's ImuSample holds: IMU frame (FRD), rates in rad/s, yaw unwrapped.
 */
#ifndef QL_ESTIMATOR_H
#define QL_ESTIMATOR_H

#include <stdint.h>
#include "autopilot.h"

/* MPU-6000 full scales the board configures: gyro +-2000 deg/s, accel +-8 g. */
#define QL_MPU_GYRO_RAD_S_PER_LSB (0.0174532925199433f / 16.4f)
#define QL_MPU_ACCEL_LSB_PER_G 4096.0f
/* a still sample: every gyro axis under 3 deg/s (the IMU model's bias is under 0.6 deg/s and
 * its noise 0.3 deg/s rms); the still mean needs 1 s of them */
#define QL_EST_STILL_LSB 49
#define QL_EST_STILL_MIN_N 200u

struct QlEstimator {
    float v[3]; /* gravity direction, body frame, |v| kept near 1 */
    float yaw;
    float tau_s;        /* accel correction on the ground [s] */
    float tau_flight_s; /* in flight [s]; <= 0: none */
    bool started;
    bool integrate_yaw;
    bool in_flight;          /* no accel correction; gyros less gyro_bias */
    float gyro_bias_lsb[3];  /* FRD, in gyro LSB (rad/s / QL_MPU_GYRO_RAD_S_PER_LSB) */
    int32_t still_sum[3];    /* on the ground: raw FRD gyro words of the still samples */
    uint32_t still_n;        /* ... and their count, since boot or the last landing */
    float dt_cached, keep[2], ka[2], kg_dt; /* gains for dt_cached: [0] ground, [1] flight */
};

/* Sensor words as read from ACCEL_XOUT_H on: (ax, ay, az, temp, gx, gy, gz), sensor frame.
 * The APM 2.x board frame (FRD) is x = sensor y, y = sensor x, z = -sensor z (ArduPilot's
 * APM2 mapping); applied here. */
void ql_est_init(QlEstimator* e, float tau_s, float tau_flight_s);
/* In flight (true): gyro-only, less the gyro biases: the mean of the still samples on the
 * ground since boot or the last landing (QL_EST_STILL_MIN_N of them at least; 8,000 in the
 * thesis's 40 s), else gyro_bias_rad_s (the calibration's 1 s mean; FRD, as it averaged the
 * estimator's own p, q, r). On the ground (false): biases ignored, the mean restarts. */
void ql_est_set_flight(QlEstimator* e, bool in_flight, const float gyro_bias_rad_s[3]);
void ql_est_update(QlEstimator* e, const int16_t raw[7], float dt_s, QlImuSample* out);

#endif
