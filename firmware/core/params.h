/* Gains, limits and timings of the onboard controller (the twin's AutopilotParams).
 *
 * Angles and rates in the IMU frame (FRD); PI rate loop in ESC microseconds:
 * u [us] = K_P [us/(rad/s)] e_rate + K_I [us/rad] integral(e_rate dt). Field order is the
 * order of the generated initializer QL_PARAMS_HORC250 (core/ql_params_gen.h).
 */
#ifndef QL_PARAMS_H
#define QL_PARAMS_H

#include <stdint.h>

#ifndef QL_MAX_ROTORS
#define QL_MAX_ROTORS 4
#endif

struct QlParams {
    float mixer[QL_MAX_ROTORS][3]; /* per rotor: (roll, pitch, yaw) coefficients [-] */
    uint8_t n_rotors;
    float rate_hz;              /* control loop rate [Hz] */
    float angle_p[3];           /* angle error -> rate setpoint [1/s] */
    float rate_limit_rad_s[3];  /* rate setpoint limits [rad/s] */
    float rate_p_us[3];         /* [us/(rad/s)] */
    float rate_i_us[3];         /* [us/rad] */
    float integrator_limit_us[3];
    float output_limit_us[3];   /* |axis command| before mixing [us] */
    float tilt_limit_rad;       /* roll/pitch setpoints clamped to +-this [rad] */
    float gyro_range_rad_s;     /* readings clipped [rad/s] */
    float pulse_min_us, pulse_max_us, pulse_off_us;
    float arm_thrust_max_us;
    float setpoint_thrust_min_us, setpoint_thrust_max_us;
    float calibration_delay_s, calibration_window_s;
    float failsafe_descend_after_s, failsafe_off_after_s;
    float descent_pulse_us;
};

#endif
