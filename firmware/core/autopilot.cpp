#include "autopilot.h"

#include "qlmath.h"

#define QL_SP_AGE_MAX_US (1ul << 29)

static uint32_t s_to_us(float s) { return ql_gt(s, 0.0f) ? (uint32_t)(s * 1e6f + 0.5f) : 0u; }

static void set_off(QlAutopilot* ap) {
    for (uint8_t k = 0; k < QL_MAX_ROTORS; k++) ap->pulses_us[k] = ap->p->pulse_off_us;
}

void ql_ap_init(QlAutopilot* ap, const QlParams* p, uint32_t t_boot_us) {
    ap->p = p;
    ap->t_boot_us = t_boot_us;
    ap->delay_us = s_to_us(p->calibration_delay_s);
    ap->fs_descend_us = s_to_us(p->failsafe_descend_after_s);
    ap->fs_off_us = s_to_us(p->failsafe_off_after_s);
    ap->dt_nominal_s = 1.0f / p->rate_hz;
    ap->dt_max_us = s_to_us(5.0f / p->rate_hz);
    ql_ctrl_init(&ap->ctrl, p);
    ql_cal_init(&ap->cal, t_boot_us + ap->delay_us, s_to_us(p->calibration_window_s));
    ap->mode = QL_MODE_CALIBRATING;
    ap->failsafe = QL_FS_NONE;
    ap->delay_passed = ap->delay_us == 0;
    ap->has_sp = false;
    ap->t_valid_us = 0;
    ap->accepted = ap->rejected = ap->unknown = 0;
    ap->t_armed_us = 0;
    ap->hold_yaw = 0.0f;
    ap->fs_thrust_us = p->pulse_min_us;
    ap->yaw = 0.0f;
    ap->has_yaw_t = false;
    ap->yaw_t_us = 0;
    for (uint8_t i = 0; i < 3; i++) ap->att[i] = ap->rates[i] = 0.0f;
    set_off(ap);
    ap->has_t_prev = false;
    ap->t_prev_us = 0;
    ap->loops = 0;
    ap->sin_off[0] = ap->sin_off[1] = 0.0f;
    ap->cos_off[0] = ap->cos_off[1] = 1.0f;
}

static void note_time(QlAutopilot* ap, uint32_t t_us) {
    if (!ap->delay_passed && ql_dt_us(t_us, ap->t_boot_us) >= (int32_t)ap->delay_us) ap->delay_passed = true;
}

void ql_setpoint_from_wire(const QlSetpointWire* w, uint8_t seq, QlSetpoint* out) {
    const float k = QL_RAD_PER_DEG / (float)QL_CDEG;
    out->roll = (float)w->roll_cdeg * k;
    out->pitch = (float)w->pitch_cdeg * k;
    out->yaw = (float)w->yaw_cdeg * k;
    out->thrust_us = (float)w->thrust_dus / (float)QL_DUS;
    out->yaw_mocap = (float)w->yaw_mocap_cdeg * k;
    out->seq = seq;
}

void ql_ap_handle_setpoint(QlAutopilot* ap, uint32_t t_us, const QlSetpoint* sp) {
    const QlParams* pr = ap->p;
    bool ok = ql_isfinite(sp->roll) && ql_isfinite(sp->pitch) && ql_isfinite(sp->yaw) &&
              ql_isfinite(sp->thrust_us) && ql_isfinite(sp->yaw_mocap);
    if (!ok || !(ql_le(pr->setpoint_thrust_min_us, sp->thrust_us) && ql_le(sp->thrust_us, pr->setpoint_thrust_max_us))) {
        ap->rejected++;
        return;
    }
    ap->accepted++;
    ap->sp = *sp;
    ap->has_sp = true;
    ap->t_valid_us = t_us;
    ap->yaw = ql_wrap_angle(sp->yaw_mocap);
    ap->yaw_t_us = t_us;
    ap->has_yaw_t = true;
    /* armed, a set point restarts the link-loss clock (see update_failsafe) */
    if (ap->mode == QL_MODE_ARMED) ap->t_armed_us = t_us;
    if (ap->failsafe == QL_FS_LEVEL_DESCEND) ap->failsafe = QL_FS_NONE;
}

static QlAckWire ack(uint8_t kind, bool accepted, uint8_t reason) {
    QlAckWire a;
    a.kind = kind;
    a.accepted = accepted ? 1 : 0;
    a.reason = reason;
    return a;
}

QlAckWire ql_ap_handle_command(QlAutopilot* ap, uint32_t t_us, uint8_t kind) {
    const QlParams* pr = ap->p;
    note_time(ap, t_us);
    switch (kind) {
        case QL_CMD_ARM:
            if (ap->mode == QL_MODE_CALIBRATING) return ack(kind, false, QL_ACK_CALIBRATING);
            if (ap->mode == QL_MODE_ARMED) return ack(kind, true, QL_ACK_ALREADY_ARMED);
            if (ap->has_sp && ql_gt(ap->sp.thrust_us, pr->arm_thrust_max_us)) return ack(kind, false, QL_ACK_THRUST_TOO_HIGH);
            ap->mode = QL_MODE_ARMED;
            ap->failsafe = QL_FS_NONE;
            ap->t_armed_us = t_us;
            ap->hold_yaw = ap->att[2];
            ql_ctrl_reset(&ap->ctrl);
            return ack(kind, true, QL_ACK_NONE);
        case QL_CMD_DISARM:
        case QL_CMD_KILL:
            if (ap->mode == QL_MODE_ARMED) ap->mode = QL_MODE_DISARMED;
            if (ap->failsafe == QL_FS_LEVEL_DESCEND) ap->failsafe = QL_FS_NONE;
            ql_ctrl_reset(&ap->ctrl);
            set_off(ap);
            return ack(kind, true, QL_ACK_NONE);
        case QL_CMD_CALIBRATE:
            if (ap->mode == QL_MODE_ARMED) return ack(kind, false, QL_ACK_ARMED);
            ap->mode = QL_MODE_CALIBRATING;
            /* restart(max(t, t_boot + delay)) */
            ql_cal_restart(&ap->cal, ap->delay_passed ? t_us : ap->t_boot_us + ap->delay_us);
            return ack(kind, true, QL_ACK_NONE);
        default:
            return ack(kind, false, QL_ACK_UNKNOWN_COMMAND);
    }
}

static void update_failsafe(QlAutopilot* ap, uint32_t t_us) {
    const QlParams* pr = ap->p;
    /* The later of arming and the last valid set point (the twin's max(t_valid, t_armed)):
     * t_armed_us is set on arming and moved by each set point accepted while armed, so the
     * silence is a difference of two recent times. Comparing t_valid with t_armed instead
     * wrapped: a set point 35.8 min older than the arming (or an armed time past 35.8 min)
     * made the silence negative and the failsafe never fired (found by firmware/fuzz). */
    int32_t silent = ql_dt_us(t_us, ap->t_armed_us);
    if (silent >= (int32_t)ap->fs_off_us) {
        ap->failsafe = QL_FS_MOTORS_OFF;
        ap->mode = QL_MODE_DISARMED;
    } else if (silent >= (int32_t)ap->fs_descend_us) {
        if (ap->failsafe != QL_FS_LEVEL_DESCEND) {
            ap->failsafe = QL_FS_LEVEL_DESCEND;
            ap->hold_yaw = ap->yaw;
            float last = ap->has_sp ? ap->sp.thrust_us : pr->pulse_min_us;
            ap->fs_thrust_us = ql_minf(pr->descent_pulse_us, last);
        }
    } else {
        ap->failsafe = QL_FS_NONE;
    }
}

const float* ql_ap_step(QlAutopilot* ap, uint32_t t_us, const QlImuSample* imu) {
    const QlParams* pr = ap->p;
    float dt = ap->dt_nominal_s;
    if (ap->has_t_prev) {
        int32_t d = ql_dt_us(t_us, ap->t_prev_us);
        if (d < 0) d = 0;
        if (d > (int32_t)ap->dt_max_us) d = (int32_t)ap->dt_max_us;
        dt = (float)d * QL_US_TO_S;
    }
    ap->has_t_prev = true;
    ap->t_prev_us = t_us;
    ap->loops++;
    note_time(ap, t_us);
    /* The last set point's time stays within the clock's wrap-safe span: its age saturates
     * at 2^29 us (8.9 min; telemetry clamps the age at 65.5 s anyway). Without this, a set
     * point 35.8 min old read as new again (telemetry age 0 ms; found by firmware/fuzz). */
    if (ap->has_sp && ql_dt_us(t_us, ap->t_valid_us) > (int32_t)QL_SP_AGE_MAX_US) ap->t_valid_us = t_us - QL_SP_AGE_MAX_US;
    const float g = pr->gyro_range_rad_s;
    float raw[5] = {
        ql_wrap_angle(ql_finitef(imu->roll)),
        ql_clampf(ql_finitef(imu->pitch), 0.5f * QL_PI),
        ql_clampf(ql_finitef(imu->p), g),
        ql_clampf(ql_finitef(imu->q), g),
        ql_clampf(ql_finitef(imu->r), g),
    };
    QlCalibration* cal = &ap->cal;
    if (ap->mode == QL_MODE_CALIBRATING && ql_cal_add(cal, t_us, raw)) {
        ap->mode = QL_MODE_DISARMED;
        for (uint8_t i = 0; i < 2; i++) {
            ap->sin_off[i] = sinf(cal->angle_offsets[i]);
            ap->cos_off[i] = cosf(cal->angle_offsets[i]);
        }
    }
    float roll = raw[0] - cal->angle_offsets[0];
    float pitch = raw[1] - cal->angle_offsets[1];
    float rates[3] = {raw[2] - cal->gyro_biases[0], raw[3] - cal->gyro_biases[1], raw[4] - cal->gyro_biases[2]};
    if (!ap->has_yaw_t) {
        ap->yaw = ql_wrap_angle(ql_finitef(imu->yaw));
    } else {
        float sr, cr, cp;
        /* the identities need the sample's own angles: not if wrap or clamp changed them */
        if (imu->has_trig && ql_feq(raw[0], imu->roll) && ql_feq(raw[1], imu->pitch)) {
            /* sin(a - o) = sin a cos o - cos a sin o; cos(a - o) = cos a cos o + sin a sin o */
            sr = imu->sin_roll * ap->cos_off[0] - imu->cos_roll * ap->sin_off[0];
            cr = imu->cos_roll * ap->cos_off[0] + imu->sin_roll * ap->sin_off[0];
            cp = imu->cos_pitch * ap->cos_off[1] + imu->sin_pitch * ap->sin_off[1];
        } else {
            sr = sinf(roll);
            cr = cosf(roll);
            cp = cosf(pitch);
        }
        float yaw_rate = (sr * rates[1] + cr * rates[2]) / ql_maxf(cp, 0.1f);
        int32_t since = ql_dt_us(t_us, ap->yaw_t_us);
        float h = since > 0 ? (float)since * QL_US_TO_S : 0.0f;
        ap->yaw = ql_wrap_angle(ap->yaw + yaw_rate * h);
        ap->yaw_t_us = t_us;
    }
    ap->att[0] = roll;
    ap->att[1] = pitch;
    ap->att[2] = ap->yaw;
    for (uint8_t i = 0; i < 3; i++) ap->rates[i] = rates[i];
    if (ap->mode == QL_MODE_ARMED) update_failsafe(ap, t_us);
    if (ap->mode != QL_MODE_ARMED) {
        ql_ctrl_reset(&ap->ctrl);
        set_off(ap);
        return ap->pulses_us;
    }
    float att_sp[3];
    float thrust;
    if (ap->failsafe == QL_FS_LEVEL_DESCEND) {
        att_sp[0] = att_sp[1] = 0.0f;
        att_sp[2] = ap->hold_yaw;
        thrust = ap->fs_thrust_us;
    } else if (!ap->has_sp) {
        att_sp[0] = att_sp[1] = 0.0f;
        att_sp[2] = ap->hold_yaw;
        thrust = pr->pulse_min_us;
    } else {
        const float lim = pr->tilt_limit_rad;
        att_sp[0] = ql_clampf(ap->sp.roll, lim);
        att_sp[1] = ql_clampf(ap->sp.pitch, lim);
        att_sp[2] = ap->sp.yaw;
        thrust = ap->sp.thrust_us;
    }
    ql_ctrl_update(&ap->ctrl, att_sp, ap->att, ap->rates, thrust, dt, ap->pulses_us);
    return ap->pulses_us;
}

float ql_ap_calibration_remaining_s(const QlAutopilot* ap, uint32_t t_us) {
    return ap->mode == QL_MODE_CALIBRATING ? ql_cal_remaining_s(&ap->cal, t_us) : 0.0f;
}

void ql_ap_status(const QlAutopilot* ap, uint32_t t_us, QlStatus* s) {
    s->mode = ap->mode;
    s->failsafe = ap->failsafe;
    s->led_on = ap->mode == QL_MODE_CALIBRATING;
    s->armed = ap->mode == QL_MODE_ARMED;
    s->calibration_remaining_s = ql_ap_calibration_remaining_s(ap, t_us);
    for (uint8_t i = 0; i < 3; i++) {
        s->attitude[i] = ap->att[i];
        s->rates[i] = ap->rates[i];
        s->integrators_us[i] = ap->ctrl.integrators_us[i];
    }
    for (uint8_t k = 0; k < QL_MAX_ROTORS; k++) s->pulses_us[k] = ap->pulses_us[k];
    s->has_seq = ap->has_sp;
    s->last_seq = ap->has_sp ? ap->sp.seq : 0;
    s->last_seq_t_us = ap->t_valid_us;
    s->setpoints_accepted = ap->accepted;
    s->setpoints_rejected = ap->rejected;
    s->unknown_messages = ap->unknown;
    s->loop_count = ap->loops;
}
