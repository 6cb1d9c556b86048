/* The firmware's logic as a pure state machine (the twin: firmware_emu/autopilot.py).
 *
 * Modes CALIBRATING (LED on) -> DISARMED <-> ARMED. Link-loss failsafe while armed, counted
 * from the last valid setpoint or from arming, whichever is later: after
 * failsafe_descend_after_s level and descend (yaw held, collective min(descent, last)),
 * after failsafe_off_after_s motors off and disarmed. Yaw (no magnetometer): the mocap yaw of
 * the latest setpoint propagated by the calibrated gyros; before the first setpoint the
 * IMU's own yaw. Time is a uint32 microsecond clock (micros()), compared wrap-safely.
 */
#ifndef QL_AUTOPILOT_H
#define QL_AUTOPILOT_H

#include <stdint.h>
#include "calibration.h"
#include "control.h"
#include "params.h"
#include "wire.h"

/* One IMU reading, IMU frame (FRD): angles [rad], rates [rad/s]; yaw gyro-integrated.
 * An estimator that already knows sin/cos of its roll and pitch passes them (has_trig): the
 * autopilot then gets the sin/cos of the calibrated angles from angle-difference identities
 * (6 multiplications) instead of calling sinf/cosf (~5,400 cycles on the AVR). */
struct QlImuSample {
    float roll, pitch, yaw, p, q, r;
    bool has_trig;
    float sin_roll, cos_roll, sin_pitch, cos_pitch;
};

/* A decoded setpoint in SI units: angles [rad] (IMU frame), thrust [us]. */
struct QlSetpoint {
    float roll, pitch, yaw, thrust_us, yaw_mocap;
    uint8_t seq;
};

struct QlAutopilot {
    const QlParams* p;
    uint32_t t_boot_us, delay_us, fs_descend_us, fs_off_us, dt_max_us;
    float dt_nominal_s;
    QlController ctrl;
    QlCalibration cal;
    uint8_t mode, failsafe;
    bool delay_passed;  /* some t >= t_boot + calibration delay has been seen */
    bool has_sp;
    QlSetpoint sp;
    uint32_t t_valid_us;
    uint32_t accepted, rejected, unknown;
    uint32_t t_armed_us;
    float hold_yaw, fs_thrust_us, yaw;
    bool has_yaw_t;
    uint32_t yaw_t_us;
    float att[3], rates[3];
    float pulses_us[QL_MAX_ROTORS];
    bool has_t_prev;
    uint32_t t_prev_us;
    uint32_t loops;
    float sin_off[2], cos_off[2]; /* of the calibration's angle offsets */
};

struct QlStatus {
    uint8_t mode, failsafe;
    bool led_on, armed;
    float calibration_remaining_s;
    float attitude[3], rates[3];
    float pulses_us[QL_MAX_ROTORS];
    float integrators_us[3];
    bool has_seq;
    uint8_t last_seq;
    uint32_t last_seq_t_us;
    uint32_t setpoints_accepted, setpoints_rejected, unknown_messages, loop_count;
};

void ql_ap_init(QlAutopilot* ap, const QlParams* p, uint32_t t_boot_us);
void ql_ap_handle_setpoint(QlAutopilot* ap, uint32_t t_us, const QlSetpoint* sp);
/* ARM / DISARM / CALIBRATE / KILL; returns the ack (kind, accepted, reason code). */
QlAckWire ql_ap_handle_command(QlAutopilot* ap, uint32_t t_us, uint8_t kind);
/* One control-loop iteration; returns the n_rotors ESC pulses [us]. */
const float* ql_ap_step(QlAutopilot* ap, uint32_t t_us, const QlImuSample* imu);
float ql_ap_calibration_remaining_s(const QlAutopilot* ap, uint32_t t_us);
void ql_ap_status(const QlAutopilot* ap, uint32_t t_us, QlStatus* out);
/* Wire setpoint (cdeg, 0.1 us) -> SI setpoint. */
void ql_setpoint_from_wire(const QlSetpointWire* w, uint8_t seq, QlSetpoint* out);

#endif
