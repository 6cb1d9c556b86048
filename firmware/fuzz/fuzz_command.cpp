/* libFuzzer target: command dispatch and the autopilot behind it (core/autopilot.cpp),
 * without a parser in front, so that every command kind (0..255), every wire set point
 * (outside the wire's range too: the autopilot must not rely on the decoder) and raw float
 * set points (NaN, infinities) reach it, interleaved with control steps in time.
 *
 * Input: [config] then records [op][dt] + payload, in order:
 *   config bits 0-1: calibration delay (0, 0.05, 2, 40 s); bits 2-3: boot time (fuzz_boot_us)
 *   dt:              time before the record (fuzz_dt_us; long gaps only while disarmed)
 *   op & 3 == 0:     ql_ap_handle_command(kind = next byte)
 *           1:       ql_ap_handle_setpoint(ql_setpoint_from_wire(10 bytes, seq = op >> 2))
 *           2:       ql_ap_handle_setpoint(5 raw little-endian floats)
 *           3:       ql_ap_step(IMU sample from 4 bytes, fuzz_imu)
 * Every call is followed by the checks of ap_model.h.
 */
#include "ap_model.h"
#include "autopilot.h"
#include "fuzz_common.h"

namespace {
QlParams g_params;
QlAutopilot g_ap, g_before;
ApModel g_m;

float f32(FuzzReader* r) {
    uint32_t u = (uint32_t)r->u16();
    u |= (uint32_t)r->u16() << 16;
    float f;
    memcpy(&f, &u, 4);
    return f;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size > 16384) return 0;
    FuzzReader r = {data, size, 0};
    uint8_t cfg = r.u8();
    g_params = fuzz_params(cfg);
    uint32_t boot = fuzz_boot_us((uint8_t)(cfg >> 2));
    ql_ap_init(&g_ap, &g_params, boot);
    model_init(&g_m, &g_params, boot);
    model_check_state(&g_m, &g_ap);
    while (!r.done()) {
        uint8_t op = r.u8();
        g_m.t += fuzz_dt_us(r.u8(), g_ap.mode != QL_MODE_ARMED);
        uint32_t t = model_now_us(&g_m);
        FUZZ_TRACE("t=%llu us (core %u) op %u mode %u fs %u: ", (unsigned long long)g_m.t, t, op & 3, g_ap.mode,
                   g_ap.failsafe);
        switch (op & 3) {
            case 0: {
                uint8_t kind = r.u8();
                g_before = g_ap;
                QlAckWire a = ql_ap_handle_command(&g_ap, t, kind);
                FUZZ_TRACE("command %u -> accepted %u reason %u\n", kind, a.accepted, a.reason);
                model_after_command(&g_m, &g_before, &g_ap, kind, a);
                break;
            }
            case 1:
            case 2: {
                QlSetpoint sp;
                if ((op & 3) == 1) {
                    QlSetpointWire w;
                    w.roll_cdeg = (int16_t)r.u16();
                    w.pitch_cdeg = (int16_t)r.u16();
                    w.yaw_cdeg = (int16_t)r.u16();
                    w.thrust_dus = r.u16();
                    w.yaw_mocap_cdeg = (int16_t)r.u16();
                    ql_setpoint_from_wire(&w, (uint8_t)(op >> 2), &sp);
                } else {
                    sp.roll = f32(&r);
                    sp.pitch = f32(&r);
                    sp.yaw = f32(&r);
                    sp.thrust_us = f32(&r);
                    sp.yaw_mocap = f32(&r);
                    sp.seq = (uint8_t)(op >> 2);
                }
                uint32_t acc0 = g_ap.accepted;
                uint8_t fs0 = g_ap.failsafe;
                ql_ap_handle_setpoint(&g_ap, t, &sp);
                FUZZ_TRACE("setpoint thrust %g yaw %g -> %s\n", (double)sp.thrust_us, (double)sp.yaw,
                           g_ap.accepted != acc0 ? "accepted" : "rejected");
                model_after_setpoint(&g_m, &g_ap, acc0, fs0);
                break;
            }
            default: {
                QlImuSample s = fuzz_imu(&r);
                uint8_t mode0 = g_ap.mode, fs0 = g_ap.failsafe;
                const float* pulses = ql_ap_step(&g_ap, t, &s);
                FUZZ_TRACE("step -> mode %u fs %u pulse0 %g\n", g_ap.mode, g_ap.failsafe, (double)pulses[0]);
                model_after_step(&g_m, &g_ap, mode0, fs0, pulses);
            }
        }
    }
    return 0;
}
