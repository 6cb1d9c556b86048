/* Attitude estimation in firmware (chosen over the MPU-6000's DMP; see firmware/README.md).
 *
 * A complementary filter on the gravity direction in the body frame, v (FRD, "down"; v =
 * (0, 0, 1) at level): propagated with the gyros, v' = v x w (exact kinematics of a vector
 * fixed in the world, explicit Euler step), and pulled towards the accelerometer's -f/g with
 * time constant tau while |f| is within 0.8-1.2 g. Roll = atan2(v_y, v_z), pitch =
 * atan2(-v_x, |v_yz|) (a polynomial atan2, 1e-5 rad); their sines and cosines come from v algebraically (no sinf/cosf) and
 * go to the autopilot with the sample. Yaw integrates the Euler yaw rate (q sin r + r cos r)
 * / cos p from the gyros only (no magnetometer); the autopilot uses it only until the first
 * setpoint brings a mocap yaw, so the board may switch it off then (integrate_yaw).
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

struct QlEstimator {
    float v[3]; /* gravity direction, body frame, |v| kept near 1 */
    float yaw;
    float tau_s;
    bool started;
    bool integrate_yaw;
    float dt_cached, keep, ka, kg_dt; /* gains for dt_cached */
};

/* Sensor words as read from ACCEL_XOUT_H on: (ax, ay, az, temp, gx, gy, gz), sensor frame.
 * The APM 2.x board frame (FRD) is x = sensor y, y = sensor x, z = -sensor z (ArduPilot's
 * APM2 mapping); applied here. */
void ql_est_init(QlEstimator* e, float tau_s);
void ql_est_update(QlEstimator* e, const int16_t raw[7], float dt_s, QlImuSample* out);

#endif
