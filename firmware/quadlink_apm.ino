/* quadlink firmware for the APM 2.6 (ATmega2560, 16 MHz): one 200 Hz loop.
 *
 * Per iteration, on the MPU-6000's data-ready (every 5 ms):
 *   read the IMU -> estimate attitude (complementary filter, core/estimator)
 *   -> bytes from the XBee into the protocol decoder -> autopilot (setpoints, commands) -> acks
 *   -> capture telemetry (10 Hz) / heartbeat (1 Hz) if due -> autopilot step (P->PI, mixer)
 *   -> ESCs; then, off the sensor-to-actuator path, encode and send what was captured; LEDs.
 * The order of receive / outgoing / step is the twin's (firmware_emu/serve.py). Everything that
 * decides something is in core/ (portable, tested on the host against firmware_emu); this file
 * and board/ only move bytes and registers.
 *
 * Watchdog (board/watchdog.h): armed at the end of setup() with a 64 ms timeout (WDTO_60MS,
 * ~6x the longest legitimate gap between two completed iterations) and kicked once per
 * completed iteration. If loop() hangs, the MCU resets: the ESC pins go to their reset state
 * (inputs, no pulses) and the firmware boots as after power-up (ESCs at pulse_off, disarmed,
 * calibration), so a hang stops the motors instead of flying on at the last throttle.
 */
#include <Arduino.h>

#include "board/board.h"
#include "board/esc.h"
#include "board/keystore.h"
#include "board/mpu6000.h"
#include "board/watchdog.h"
#include "core/comms.h"
#include "core/estimator.h"
#include "core/ql_params_gen.h"

#ifndef QL_PROTOCOL
#define QL_PROTOCOL QL_PROTO_V2
#endif
#define EST_TAU_S 1.0f
#ifndef EST_TAU_FLIGHT_S
#define EST_TAU_FLIGHT_S 0.0f /* none: measured best (point-to-point on the ELF, seed 3: steady error 2.1 cm with none, 3.6 cm at 20 s, 4.2 cm at 10 s) */
#endif

static const QlParams kParams = QL_PARAMS_HORC250;
static QlFirmware fw;
static QlEstimator est;
static bool imu_ok;
static uint32_t t_prev;
static uint8_t rx[64];
static uint8_t tx[QL_OUTGOING_MAX > 4 * QL_ACK_FRAME_LEN ? QL_OUTGOING_MAX : 4 * QL_ACK_FRAME_LEN];

#ifdef QL_TEST_HANG
/* TEST BUILD ONLY (make hil-hang-elf, -DQL_TEST_HANG; never in the flight ELF): the radio
 * bytes "QL-TEST-HANG" (12, never a v2 frame's run: they only reach the decoder as skipped
 * bytes) hang loop() for good, with interrupts on, so the watchdog must reset the MCU. */
static const char kTestHangMagic[] = "QL-TEST-HANG";
extern "C" void __attribute__((noinline)) ql_test_hang_scan(const uint8_t* b, size_t n) {
    static uint8_t matched;
    for (size_t i = 0; i < n; i++) {
        if (b[i] == (uint8_t)kTestHangMagic[matched]) {
            if (++matched == sizeof kTestHangMagic - 1) for (;;) { }
        } else {
            matched = b[i] == (uint8_t)kTestHangMagic[0];
        }
    }
}
#endif

void setup() {
    board_init();
    esc_init(kParams.pulse_off_us);
    imu_ok = mpu_init();
    ql_est_init(&est, EST_TAU_S, EST_TAU_FLIGHT_S);
    t_prev = micros();
    ql_fw_init(&fw, &kParams, QL_PROTOCOL, t_prev, 10.0f, 1.0f, XBEE_BAUD, 3.0f);
    /* telemetry tells the ground why this boot happened (watchdog, brown-out, reset pin) */
    ql_fw_set_reset_cause(&fw, reset_cause_code());
    { /* authenticated frames only, if a key was provisioned into EEPROM (board/keystore.h) */
        uint8_t rec[QL_AUTH_RECORD_LEN];
        keystore_read(rec);
        ql_fw_auth_from_record(&fw, rec);
        memset(rec, 0, sizeof rec);
    }
    /* last: mpu_init() takes ~200 ms of delays; until here the ESCs sit at pulse_off, so a
     * hang in setup() cannot fly away. (.init3 disabled a watchdog left on by a WDT reset.) */
    wdt_start();
}

void loop() {
    uint32_t t;
    bool drdy;
    if (!sched_poll(&t, &drdy)) return;
    /* integrate over the sensor's own sample period (its clock, not micros() jitter); the
     * estimator caches its gains for a constant dt */
    float dt = drdy ? 1.0f / (float)LOOP_HZ : (float)(t - t_prev) * 1e-6f;
    t_prev = t;

    QlImuSample s;
    if (imu_ok) {
        int16_t raw[7];
        mpu_read(raw);
        est.integrate_yaw = !fw.ap.has_yaw_t; /* the autopilot ignores it after the first setpoint */
        /* armed: gyro-only with the calibrated biases (thrust's specific force has no tilt) */
        bool flying = fw.ap.mode == QL_MODE_ARMED;
        if (flying != est.in_flight) ql_est_set_flight(&est, flying, fw.ap.cal.gyro_biases);
        ql_est_update(&est, raw, dt, &s);
    }

    size_t n = uart_read(rx, sizeof rx); /* also with none: the idle-line flush needs the call */
#ifdef QL_TEST_HANG
    ql_test_hang_scan(rx, n);
#endif
    uart_write(tx, ql_fw_receive(&fw, t, rx, n, tx, sizeof tx));
    bool send = ql_fw_outgoing_capture(&fw, t); /* the twin's point: before the step */

    if (!imu_ok) { /* no sensor: never fly; blink the red LED */
        float off[QL_MAX_ROTORS];
        for (uint8_t k = 0; k < QL_MAX_ROTORS; k++) off[k] = kParams.pulse_off_us;
        esc_write(off, kParams.n_rotors);
        leds_set((t >> 18) & 1, false, false);
    } else {
        const float* pulses = ql_fw_step(&fw, t, &s);
        esc_write(pulses, kParams.n_rotors);
    }
    /* after the ESC write: quantise and frame what was captured (10 Hz, ~15k cycles) */
    if (send) uart_write(tx, ql_fw_outgoing_encode(&fw, tx));
    /* the iteration completed (ESCs written, telemetry out): only here, never in sched_poll's
     * wait, so a loop that stops completing iterations is reset after 64 ms */
    wdt_kick();
    if (!imu_ok) return;

    QlStatus st;
    ql_ap_status(&fw.ap, t, &st);
    bool link = st.has_seq && (int32_t)(t - st.last_seq_t_us) < 500000L;
    leds_set(st.led_on, st.armed, link);
}
