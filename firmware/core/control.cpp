#include "control.h"

#include "qlmath.h"

void ql_ctrl_init(QlController* c, const QlParams* p) {
    c->p = p;
    /* Terms with a coefficient of 0 or +-1 are skipped or added: bit-exact with the twin's
     * thrust + m0 u0 + m1 u1 + m2 u2 (x + 0 u = x, 1 u = u), and a plus/X quad's mixer is
     * all 0 and +-1, which halves the mixer's float operations on the AVR. */
    for (uint8_t k = 0; k < QL_MAX_ROTORS; k++)
        for (uint8_t j = 0; j < 3; j++) {
            float m = p->mixer[k][j];
            c->mix_op[k][j] = m == 0.0f ? 0 : (m == 1.0f ? 1 : (m == -1.0f ? -1 : 2));
        }
    ql_ctrl_reset(c);
}

void ql_ctrl_reset(QlController* c) {
    for (uint8_t i = 0; i < 3; i++) c->integrators_us[i] = c->rate_setpoint[i] = c->command_us[i] = 0.0f;
    c->saturated = false;
}

void ql_ctrl_update(QlController* c, const float sp[3], const float att[3], const float rates[3],
                    float thrust_us, float dt, float* pulses) {
    const QlParams* pr = c->p;
    float rate_err[3], u[3];
    bool u_clipped[3];
    for (uint8_t i = 0; i < 3; i++) {
        float e = sp[i] - att[i];
        if (i == 2) e = ql_wrap_angle(e);
        float rs = ql_clampf(pr->angle_p[i] * e, pr->rate_limit_rad_s[i]);
        float re = rs - rates[i];
        float ur = pr->rate_p_us[i] * re + c->integrators_us[i];
        float ui = ql_clampf(ur, pr->output_limit_us[i]);
        c->rate_setpoint[i] = rs;
        rate_err[i] = re;
        u[i] = ui;
        u_clipped[i] = !ql_feq(ui, ur);
    }
    const float lo = pr->pulse_min_us, hi = pr->pulse_max_us;
    bool motor_sat = false;
    for (uint8_t k = 0; k < pr->n_rotors; k++) {
        const float* row = pr->mixer[k];
        const int8_t* op = c->mix_op[k];
        float raw = thrust_us;
        for (uint8_t j = 0; j < 3; j++) {
            if (op[j] == 1) raw += u[j];
            else if (op[j] == -1) raw -= u[j];
            else if (op[j] == 2) raw += row[j] * u[j];
        }
        if (!(raw >= lo && raw <= hi)) { /* below, above, or NaN (the twin's three tests) */
            motor_sat = true;
            raw = !ql_ge(raw, lo) ? lo : (ql_gt(raw, hi) ? hi : raw);
        }
        pulses[k] = raw;
    }
    bool any_sat = motor_sat;
    for (uint8_t i = 0; i < 3; i++) {
        bool axis_sat = u_clipped[i] || motor_sat;
        any_sat = any_sat || axis_sat;
        if (axis_sat && ql_signf(rate_err[i]) == ql_signf(u[i])) continue;
        c->integrators_us[i] =
            ql_clampf(c->integrators_us[i] + pr->rate_i_us[i] * rate_err[i] * dt, pr->integrator_limit_us[i]);
    }
    for (uint8_t i = 0; i < 3; i++) c->command_us[i] = u[i];
    c->saturated = any_sat;
}
