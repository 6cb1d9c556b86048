/* The autopilot's invariants (core/autopilot.h, PROTOCOL.md), checked by the command and
 * receive targets after every call into the core. ApModel keeps its own 64-bit clock and the
 * few facts the checks need (when it armed, when the last setpoint was accepted, whether a
 * calibration has finished), so a wrap or sign error in the core's uint32 time arithmetic
 * shows up as a contradiction:
 *
 *   - mode and failsafe stage are valid codes; ARMED never with MOTORS_OFF;
 *   - ARMED only after a calibration finished (since boot or the last accepted CALIBRATE), and
 *     never before t_boot + delay + window;
 *   - the link-loss failsafe is a function of the silence s (time since the later of arming
 *     and the last accepted setpoint): while armed, s < descend -> NONE, descend <= s < off ->
 *     LEVEL_DESCEND; a step at s >= off disarms with MOTORS_OFF, and nothing else disarms in
 *     a step; a step never lowers the stage;
 *   - pulses: disarmed all pulse_off, armed each in [pulse_min, pulse_max], never NaN;
 *   - attitude, rates and integrators finite, integrators within their limits;
 *   - counters: setpoints accepted + rejected = offered, loops = steps;
 *   - acks: kind echoed, accepted 0/1, a known reason, and the transition the reason names.
 */
#ifndef QL_FUZZ_AP_MODEL_H
#define QL_FUZZ_AP_MODEL_H

#include "autopilot.h"
#include "fuzz_common.h"

struct ApModel {
    const QlParams* p;
    uint64_t t;         /* us since boot, never wraps */
    uint32_t t_boot_us; /* the core's clock = t_boot_us + t (mod 2^32) */
    bool calibrated;
    uint64_t t_armed, t_sp;
    bool has_sp;
    uint32_t offered, steps;
};

static inline void model_init(ApModel* m, const QlParams* p, uint32_t t_boot_us) {
    memset(m, 0, sizeof *m);
    m->p = p;
    m->t_boot_us = t_boot_us;
}

static inline uint32_t model_now_us(const ApModel* m) { return m->t_boot_us + (uint32_t)m->t; }

static inline uint64_t model_silence(const ApModel* m) {
    uint64_t ref = m->has_sp && m->t_sp > m->t_armed ? m->t_sp : m->t_armed;
    return m->t - ref;
}

static inline uint32_t model_s_to_us(float s) { return s > 0.0f ? (uint32_t)(s * 1e6f + 0.5f) : 0u; }

/* Checks that hold after any call. */
static inline void model_check_state(const ApModel* m, const QlAutopilot* ap) {
    FUZZ_CHECK(QL_MODE_VALID(ap->mode), "mode %u", ap->mode);
    FUZZ_CHECK(QL_FS_VALID(ap->failsafe), "failsafe %u", ap->failsafe);
    FUZZ_CHECK(!(ap->mode == QL_MODE_ARMED && ap->failsafe == QL_FS_MOTORS_OFF), "armed with motors off");
    if (ap->mode == QL_MODE_ARMED) {
        FUZZ_CHECK(m->calibrated, "armed without a finished calibration");
        uint64_t first = (uint64_t)model_s_to_us(m->p->calibration_delay_s) + model_s_to_us(m->p->calibration_window_s);
        FUZZ_CHECK(m->t >= first, "armed at %llu us, before the first calibration can end (%llu us)",
                   (unsigned long long)m->t, (unsigned long long)first);
    }
    FUZZ_CHECK(ap->accepted + ap->rejected == m->offered, "setpoints %u + %u != offered %u", ap->accepted,
               ap->rejected, m->offered);
    FUZZ_CHECK(ap->loops == m->steps, "loops %u != steps %u", ap->loops, m->steps);
    for (int i = 0; i < 3; i++) {
        FUZZ_CHECK(isfinite(ap->att[i]) && isfinite(ap->rates[i]), "attitude/rate %d not finite", i);
        float lim = m->p->integrator_limit_us[i];
        float v = ap->ctrl.integrators_us[i];
        FUZZ_CHECK(isfinite(v) && v >= -lim && v <= lim, "integrator %d = %g", i, (double)v);
    }
    /* roll and pitch are a wrapped/clamped reading minus a mean of such readings */
    FUZZ_CHECK(fabsf(ap->att[0]) <= 6.2832f && fabsf(ap->att[1]) <= 3.1416f, "roll %g pitch %g",
               (double)ap->att[0], (double)ap->att[1]);
    FUZZ_CHECK(ap->att[2] >= -3.1416f && ap->att[2] <= 3.1416f, "yaw %g not wrapped", (double)ap->att[2]);
}

/* Around ql_ap_step: `mode0`, `fs0` are the mode and stage before it. */
static inline void model_after_step(ApModel* m, const QlAutopilot* ap, uint8_t mode0, uint8_t fs0,
                                    const float* pulses) {
    const QlParams* p = m->p;
    m->steps++;
    if (mode0 == QL_MODE_CALIBRATING && ap->mode == QL_MODE_DISARMED) m->calibrated = true;
    FUZZ_CHECK(!(mode0 != QL_MODE_ARMED && ap->mode == QL_MODE_ARMED), "a step armed");
    FUZZ_CHECK(!(mode0 == QL_MODE_DISARMED && ap->mode != QL_MODE_DISARMED), "a step left DISARMED");
    uint64_t s = model_silence(m);
    uint32_t off = model_s_to_us(p->failsafe_off_after_s), descend = model_s_to_us(p->failsafe_descend_after_s);
    if (mode0 == QL_MODE_ARMED) {
        FUZZ_CHECK(ap->failsafe >= fs0, "a step lowered the failsafe stage %u -> %u (silence %llu us)", fs0,
                   ap->failsafe, (unsigned long long)s);
        if (s >= off) {
            FUZZ_CHECK(ap->mode == QL_MODE_DISARMED && ap->failsafe == QL_FS_MOTORS_OFF,
                       "link silent %llu us >= %u us but mode %u failsafe %u", (unsigned long long)s, off,
                       ap->mode, ap->failsafe);
        } else {
            FUZZ_CHECK(ap->mode == QL_MODE_ARMED, "disarmed by a step at silence %llu us < %u us",
                       (unsigned long long)s, off);
            uint8_t want = s >= descend ? QL_FS_LEVEL_DESCEND : QL_FS_NONE;
            FUZZ_CHECK(ap->failsafe == want, "failsafe %u at silence %llu us, expected %u", ap->failsafe,
                       (unsigned long long)s, want);
        }
    }
    FUZZ_CHECK(pulses == ap->pulses_us, "step returned another buffer");
    for (uint8_t k = 0; k < QL_MAX_ROTORS; k++) {
        float v = pulses[k];
        if (ap->mode == QL_MODE_ARMED && k < p->n_rotors)
            FUZZ_CHECK(v >= p->pulse_min_us && v <= p->pulse_max_us, "armed pulse %u = %g", k, (double)v);
        else
            FUZZ_CHECK(v == p->pulse_off_us, "disarmed pulse %u = %g", k, (double)v);
    }
    model_check_state(m, ap);
}

/* Around ql_ap_handle_setpoint (the core's accepted counter says whether it took it). */
static inline void model_after_setpoint(ApModel* m, const QlAutopilot* ap, uint32_t accepted0, uint8_t fs0) {
    m->offered++;
    if (ap->accepted != accepted0) {
        m->has_sp = true;
        m->t_sp = m->t;
        FUZZ_CHECK(ap->failsafe == (fs0 == QL_FS_LEVEL_DESCEND ? QL_FS_NONE : fs0), "setpoint: failsafe %u -> %u",
                   fs0, ap->failsafe);
    }
    model_check_state(m, ap);
}

/* Around ql_ap_handle_command: the state before it is `before`. */
static inline void model_after_command(ApModel* m, const QlAutopilot* before, const QlAutopilot* ap,
                                       uint8_t kind, QlAckWire a) {
    FUZZ_CHECK(a.kind == kind, "ack kind %u for %u", a.kind, kind);
    FUZZ_CHECK(a.accepted <= 1 && QL_ACK_VALID(a.reason), "ack accepted %u reason %u", a.accepted, a.reason);
    uint8_t mode0 = before->mode;
    switch (kind) {
        case QL_CMD_ARM:
            if (mode0 == QL_MODE_CALIBRATING) {
                FUZZ_CHECK(!a.accepted && a.reason == QL_ACK_CALIBRATING && ap->mode == mode0, "ARM while calibrating");
            } else if (mode0 == QL_MODE_ARMED) {
                FUZZ_CHECK(a.accepted && a.reason == QL_ACK_ALREADY_ARMED && ap->mode == mode0, "ARM while armed");
            } else if (a.accepted) {
                FUZZ_CHECK(a.reason == QL_ACK_NONE && ap->mode == QL_MODE_ARMED && ap->failsafe == QL_FS_NONE,
                           "ARM accepted: mode %u failsafe %u", ap->mode, ap->failsafe);
                FUZZ_CHECK(!(before->has_sp && before->sp.thrust_us > m->p->arm_thrust_max_us),
                           "armed with setpoint thrust %g", (double)before->sp.thrust_us);
                m->t_armed = m->t;
            } else {
                FUZZ_CHECK(a.reason == QL_ACK_THRUST_TOO_HIGH && before->has_sp &&
                               before->sp.thrust_us > m->p->arm_thrust_max_us && ap->mode == mode0,
                           "ARM refused: reason %u", a.reason);
            }
            break;
        case QL_CMD_DISARM:
        case QL_CMD_KILL:
            FUZZ_CHECK(a.accepted && a.reason == QL_ACK_NONE, "DISARM/KILL refused");
            FUZZ_CHECK(ap->mode == (mode0 == QL_MODE_ARMED ? QL_MODE_DISARMED : mode0), "DISARM: mode %u -> %u", mode0,
                       ap->mode);
            FUZZ_CHECK(ap->failsafe != QL_FS_LEVEL_DESCEND, "DISARM left LEVEL_DESCEND");
            for (uint8_t k = 0; k < QL_MAX_ROTORS; k++)
                FUZZ_CHECK(ap->pulses_us[k] == m->p->pulse_off_us, "DISARM: pulse %u = %g", k, (double)ap->pulses_us[k]);
            break;
        case QL_CMD_CALIBRATE:
            if (mode0 == QL_MODE_ARMED) {
                FUZZ_CHECK(!a.accepted && a.reason == QL_ACK_ARMED && ap->mode == mode0, "CALIBRATE while armed");
            } else {
                FUZZ_CHECK(a.accepted && a.reason == QL_ACK_NONE && ap->mode == QL_MODE_CALIBRATING,
                           "CALIBRATE: accepted %u mode %u", a.accepted, ap->mode);
                m->calibrated = false;
            }
            break;
        default:
            FUZZ_CHECK(!a.accepted && a.reason == QL_ACK_UNKNOWN_COMMAND, "unknown command %u: accepted %u reason %u",
                       kind, a.accepted, a.reason);
            FUZZ_CHECK(ap->mode == mode0 && ap->failsafe == before->failsafe && ap->has_sp == before->has_sp,
                       "unknown command %u changed the state", kind);
    }
    model_check_state(m, ap);
}

#endif
