/* Cycle-count harness for simavr (ATmega2560 @ 16 MHz): no Arduino core, no hardware.
 *
 * Timer1 runs at clk/1 with an overflow interrupt extending it to 32 bits; each measured
 * section is bracketed by two reads and the bracket's own cost (measured empty) is subtracted.
 * The method is checked on a section of known length (__builtin_avr_delay_cycles). One
 * iteration is what the sketch's loop() does every 5 ms: convert raw MPU words, estimate
 * attitude, decode one 16-byte setpoint frame (CRC, dispatch to the autopilot), capture
 * telemetry/heartbeat when due, autopilot step (yaw propagation, P->PI, mixer), pulse -> ticks
 * ("core": the sensor-to-actuator path); then, as the sketch does after the ESC write, encode
 * what was captured (quantisation, CRC, framing).
 * Results go to UART0, which simavr prints; benchmarks/firmware_cycles.py parses the line.
 * Built with -DQL_BENCH_AUTH (make bench-auth / cycles-auth), the firmware takes authenticated
 * frames only (core/auth.h) and every frame fed is sealed with a fresh counter, so the
 * iteration includes the tag check (firmware/PROTOCOL.md "Authenticated frames").
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "cycle_timer.h"
#include "uart0.h"
#include "../board/esc.h"
#include <string.h>

#include "../core/comms.h"
#include "../core/crc16.h"
#include "../core/estimator.h"
#include "../core/ql_params_gen.h"

static void kvs(const char* k, float x, float scale) { /* signed, x * scale rounded */
    float v = x * scale;
    int32_t q = (int32_t)(v < 0.0f ? v - 0.5f : v + 0.5f);
    putc0(' ');
    puts0(k);
    putc0('=');
    if (q < 0) {
        putc0('-');
        q = -q;
    }
    putu((uint32_t)q);
}

static uint32_t rng = 12345u;
static int16_t rnd(int16_t span) { /* uniform-ish in [-span, span] */
    rng = rng * 1664525u + 1013904223u;
    return (int16_t)((int32_t)((rng >> 16) % (uint32_t)(2 * (int32_t)span + 1)) - span); /* int is 16-bit here */
}

static QlParams params = QL_PARAMS_HORC250;
static QlFirmware fw;
static QlEstimator est;
static uint8_t tx[QL_OUTGOING_MAX + 4 * QL_ACK_FRAME_LEN];
static volatile uint16_t sink_ocr[4];
static uint32_t overhead;

#ifdef QL_BENCH_AUTH
static const uint8_t kBenchKey[QL_MAC_KEY_LEN] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
static QlChaskeyKey bench_key;
static uint32_t bench_counter = 1;
#define QL_BENCH_EXTRA QL_AUTH_LEN
#else
#define QL_BENCH_EXTRA 0
#endif

/* the frame the ground would send: plain, or sealed with the next counter (QL_BENCH_AUTH) */
static uint8_t ground_frame(uint8_t id, uint8_t seq, const uint8_t* plain, uint8_t* out) {
#ifdef QL_BENCH_AUTH
    return ql_auth_build_frame(&bench_key, id, seq, plain + 4, plain[1], bench_counter++, out);
#else
    (void)id, (void)seq;
    memcpy(out, plain, (size_t)(QL_OVERHEAD + plain[1]));
    return (uint8_t)(QL_OVERHEAD + plain[1]);
#endif
}

struct Split {
    uint32_t total, core, rx, est, cap, step, out;
};

static void iteration(uint32_t t, const uint8_t* frame, uint8_t len, const int16_t raw[7], Split* sp) {
    uint32_t c0 = cycles();
    QlImuSample s;
    est.integrate_yaw = !fw.ap.has_yaw_t; /* as the sketch: gyro yaw only until mocap yaw */
    ql_est_update(&est, raw, 0.005f, &s);
    uint32_t c1 = cycles();
    size_t r = ql_fw_receive(&fw, t, frame, len, tx, sizeof tx);
    uint32_t c2 = cycles();
    bool send = ql_fw_outgoing_capture(&fw, t);
    uint32_t c3 = cycles();
    const float* p = ql_fw_step(&fw, t, &s);
    for (uint8_t k = 0; k < 4; k++) sink_ocr[k] = esc_ticks_from_us(p[k]);
    uint32_t c4 = cycles();
    if (send) ql_fw_outgoing_encode(&fw, tx + r); /* after the ESC write, as the sketch */
    uint32_t c5 = cycles();
    sp->est = c1 - c0 - overhead;
    sp->rx = c2 - c1 - overhead;
    sp->cap = c3 - c2 - overhead;
    sp->step = c4 - c3 - overhead;
    sp->core = c4 - c0 - overhead;
    sp->out = send ? c5 - c4 - overhead : 0;
    sp->total = c5 - c0 - 2 * overhead;
}

int main(void) {
    overhead = bench_start();
    uint32_t a, b;
    a = cycles();
    __builtin_avr_delay_cycles(10000);
    b = cycles();
    uint32_t check = b - a - overhead;

    /* calibrate quickly (same code path, short window), then arm */
    params.calibration_delay_s = 0.02f;
    params.calibration_window_s = 0.02f;
    ql_est_init(&est, 1.0f, 0.0f);
    uint32_t t = 1000u;
    ql_fw_init(&fw, &params, QL_PROTO_V2, t, 10.0f, 1.0f, 19200u, 3.0f);
#ifdef QL_BENCH_AUTH
    ql_chaskey_schedule(&bench_key, kBenchKey);
    ql_fw_set_auth(&fw, kBenchKey, 0);
#endif
    int16_t raw[7] = {0, 0, 4096, 0, 0, 0, 0};
    uint8_t plain[QL_OVERHEAD + QL_LEN_SETPOINT];
    uint8_t frame[QL_OVERHEAD + QL_LEN_SETPOINT + QL_BENCH_EXTRA];
    Split sp;
    QlSetpointWire w = {0, 0, 0, 11000, 0};
    ql_v2_encode_setpoint(&w, 0, plain);
    uint8_t len;
    for (uint8_t i = 0; i < 20; i++, t += 5000u) {
        len = ground_frame(QL_ID_SETPOINT, 0, plain, frame);
        iteration(t, frame, len, raw, &sp);
    }
    uint8_t arm_plain[QL_OVERHEAD + QL_LEN_COMMAND];
    uint8_t arm[QL_OVERHEAD + QL_LEN_COMMAND + QL_BENCH_EXTRA];
    ql_v2_encode_command(QL_CMD_ARM, 1, arm_plain);
    uint8_t alen = ground_frame(QL_ID_COMMAND, 1, arm_plain, arm);
    ql_fw_receive(&fw, t, arm, alen, tx, sizeof tx);
    uint8_t mode_after_arm = fw.ap.mode;

    uint32_t n = 0, sum = 0, mx = 0, mn = 0xFFFFFFFFu, tlm_mx = 0, rx_mx = 0, est_mx = 0, step_mx = 0,
             out_mx = 0, core_mx = 0, cap_mx = 0;
    Split worst = {0, 0, 0, 0, 0, 0, 0};
    uint16_t worst_i = 0;
    for (uint16_t i = 0; i < 400; i++, t += 5000u) {
        w.roll_cdeg = rnd(2500);
        w.pitch_cdeg = rnd(2500);
        w.yaw_cdeg = rnd(18000);
        w.thrust_dus = (uint16_t)(15000 + rnd(3000));
        w.yaw_mocap_cdeg = rnd(18000);
        ql_v2_encode_setpoint(&w, (uint8_t)i, plain);
        len = ground_frame(QL_ID_SETPOINT, (uint8_t)i, plain, frame);
        for (uint8_t k = 0; k < 7; k++) raw[k] = (int16_t)(rnd(400) + (k == 2 ? 4096 : 0));
        iteration(t, frame, len, raw, &sp);
        n++;
        sum += sp.total;
        if (sp.total > mx) {
            mx = sp.total;
            worst = sp;
            worst_i = i;
        }
        if (sp.core > core_mx) core_mx = sp.core; /* the iteration: parse, estimate, control, mix */
        if (sp.cap > cap_mx) cap_mx = sp.cap;
        if (sp.total < mn) mn = sp.total;
        if (sp.out > 0 && sp.total > tlm_mx) tlm_mx = sp.total; /* iterations that sent something */
        if (sp.rx > rx_mx) rx_mx = sp.rx;
        if (sp.est > est_mx) est_mx = sp.est;
        if (sp.step > step_mx) step_mx = sp.step;
        if (sp.out > out_mx) out_mx = sp.out;
    }
    static const uint8_t check_str[] = "123456789";
    puts0("QL_BENCH");
    kv("f_cpu", F_CPU);
    kv("budget", F_CPU / 200u);
    kv("overhead", overhead);
    kv("delay10000", check);
    kv("crc", ql_crc16(check_str, 9));
    kv("armed", mode_after_arm == QL_MODE_ARMED && fw.ap.mode == QL_MODE_ARMED);
    kv("failsafe", fw.ap.failsafe);
    kv("accepted", fw.ap.accepted);
    puts0("\nQL_BENCH");
    kv("iters", n);
    kv("iter_min", mn);
    kv("iter_mean", sum / n);
    kv("iter_max", mx);
    kv("iter_tlm_max", tlm_mx);
    kv("iter_core_max", core_mx);
    puts0("\nQL_BENCH");
    kv("est_max", est_mx);
    kv("rx_max", rx_mx);
    kv("step_max", step_mx);
    kv("out_max", out_mx);
    kv("cap_max", cap_mx);
    puts0("\nQL_BENCH");
    kv("worst_i", worst_i);
    kv("worst_est", worst.est);
    kv("worst_rx", worst.rx);
    kv("worst_out", worst.out);
    kv("worst_core", worst.core);
    kv("worst_step", worst.step);
    /* final state, for the AVR-vs-host check (tests/firmware/test_firmware_build.py replays the run) */
    puts0("\nQL_BENCH");
    for (uint8_t k = 0; k < 4; k++) {
        static const char* names[4] = {"p0_mus", "p1_mus", "p2_mus", "p3_mus"};
        kvs(names[k], fw.ap.pulses_us[k], 1000.0f);
    }
    kvs("i0_mus", fw.ap.ctrl.integrators_us[0], 1000.0f);
    kvs("i1_mus", fw.ap.ctrl.integrators_us[1], 1000.0f);
    kvs("i2_mus", fw.ap.ctrl.integrators_us[2], 1000.0f);
    puts0("\nQL_BENCH");
    kvs("roll_urad", fw.ap.att[0], 1e6f);
    kvs("pitch_urad", fw.ap.att[1], 1e6f);
    kvs("yaw_urad", fw.ap.att[2], 1e6f);
    kv("frames_ok", fw.dec.v2.c.frames_ok);
    kv("loops", fw.ap.loops);
    puts0("\n");
    __builtin_avr_delay_cycles(20000); /* let the last byte leave the UART */
    cli();
    sleep_cpu(); /* simavr: sleeping with interrupts off ends the run */
    return 0;
}
