/* The onboard attitude law (the twin's AttitudeController): P on angle -> rate setpoint,
 * PI on rate -> axis commands -> mixer. Anti-windup: integrator clamp plus conditional
 * integration (a saturated axis only integrates back out of saturation). */
#ifndef QL_CONTROL_H
#define QL_CONTROL_H

#include "params.h"

struct QlController {
    const QlParams* p;
    int8_t mix_op[QL_MAX_ROTORS][3]; /* 0: coefficient 0, +1/-1: add/subtract, 2: multiply */
    float integrators_us[3];
    float rate_setpoint[3];
    float command_us[3];
    bool saturated;
};

void ql_ctrl_init(QlController* c, const QlParams* p);
void ql_ctrl_reset(QlController* c);
/* sp, att: (roll, pitch, yaw) [rad]; rates: (p, q, r) [rad/s]; thrust [us]; dt [s];
 * pulses: n_rotors outputs clamped to [pulse_min, pulse_max] [us]. */
void ql_ctrl_update(QlController* c, const float sp[3], const float att[3], const float rates[3],
                    float thrust_us, float dt, float* pulses);

#endif
