/* The board's communication layer (the twin: firmware_emu/firmware.py): received bytes go
 * through the protocol decoder into the autopilot; acks come back; telemetry (10 Hz) and
 * heartbeats (1 Hz) are produced on the vehicle's clock. v1 is set-point only: no downlink.
 * Received heartbeats are the board's business (counted here), not the autopilot's. */
#ifndef QL_COMMS_H
#define QL_COMMS_H

#include <stddef.h>
#include <stdint.h>
#include "autopilot.h"
#include "v1.h"
#include "v2.h"

#define QL_PROTO_V1 1
#define QL_PROTO_V2 2
#define QL_ACK_FRAME_LEN (QL_OVERHEAD + QL_LEN_ACK)
#define QL_OUTGOING_MAX (2 * QL_OVERHEAD + QL_LEN_TELEMETRY + QL_LEN_HEARTBEAT)

/* A uint32 microsecond clock extended to whole milliseconds plus a remainder, so that
 * telemetry and heartbeat times keep counting past the 71-minute wrap of micros(). */
struct QlClock {
    uint32_t ms;
    uint16_t rem_us;
    uint32_t last_us;
};

/* What telemetry and heartbeat carry, captured when due (cheap), encoded later (not). */
struct QlOutgoing {
    bool tlm, hb;
    uint32_t t_us;
    QlStatus s;
    uint32_t frames_ok, frames_bad, bytes_skipped;
    float loop_rate_hz;
    uint32_t t_ms, hb_t_us;
    uint8_t tlm_seq, hb_seq;
};

struct QlFirmware {
    uint8_t protocol;
    QlAutopilot ap;
    union {
        QlV2Decoder v2;
        QlV1Decoder v1;
    } dec;
    uint32_t tlm_period_us, hb_period_us;
    uint32_t next_tlm_us, next_hb_us;
    uint16_t tlm_seq, hb_seq;
    QlClock clock;
    uint32_t boot_ms;
    uint16_t boot_rem_us;
    /* telemetry loop rate (the protocol's TelemetryBuilder): loops/time since the last build */
    bool tlm_has_prev;
    uint32_t tlm_prev_t_us, tlm_prev_loops;
    float tlm_rate_hz;
    /* idle line: after idle_us without bytes, a partial frame is flushed (the twin's receive) */
    float idle_us;
    bool has_last_rx;
    uint32_t last_rx_us;
    uint32_t heartbeats;           /* heartbeats received */
    QlHeartbeatWire last_heartbeat;
    uint8_t last_heartbeat_seq;
    /* replies of the current receive() call */
    uint8_t* reply;
    size_t reply_cap, reply_len;
    uint32_t reply_dropped;        /* acks that did not fit the caller's buffer */
    uint32_t t_rx_us;
    QlOutgoing out;
    uint8_t reset_cause;           /* QL_RESET_*: why the MCU last reset (telemetry flags bits 3-4) */
    QlAuthRx auth;                 /* authenticated frames (auth.h), used once ql_fw_set_auth is called */
};

void ql_fw_init(QlFirmware* fw, const QlParams* p, uint8_t protocol, uint32_t t_boot_us,
                float telemetry_rate_hz, float heartbeat_rate_hz, uint32_t baud, float idle_chars);
/* Why the MCU last reset, for telemetry (QL_RESET_POWER_ON .. QL_RESET_WATCHDOG; anything else
 * is sent as power-on). The core reads no hardware: the board derives the code from MCUSR
 * (board/watchdog.h reset_cause_code()) and passes it in once, after ql_fw_init (which sets
 * power-on, as the twin's FirmwareConfig default). */
void ql_fw_set_reset_cause(QlFirmware* fw, uint8_t cause);
/* Bytes from the radio at t (call every loop, also with none: after idle_chars character
 * times of silence a partial frame is flushed); writes the replies (acks) to out, returns
 * their length. */
size_t ql_fw_receive(QlFirmware* fw, uint32_t t_us, const uint8_t* data, size_t n, uint8_t* out, size_t cap);
/* Telemetry and heartbeat due at t (v2 only); out needs QL_OUTGOING_MAX bytes.
 * = ql_fw_outgoing_capture(t) then ql_fw_outgoing_encode(out). The board captures at the
 * twin's point in the loop (before the step) and encodes after the ESC write, so the
 * quantisation and CRC (~15k cycles at 10 Hz) stay out of the sensor-to-actuator path while
 * the bytes are the twin's. A capture replaces one that was never encoded. */
size_t ql_fw_outgoing(QlFirmware* fw, uint32_t t_us, uint8_t* out);
bool ql_fw_outgoing_capture(QlFirmware* fw, uint32_t t_us);
size_t ql_fw_outgoing_encode(QlFirmware* fw, uint8_t* out);
/* The telemetry snapshot at t, as on the wire (advances the loop-rate window). */
void ql_fw_telemetry(QlFirmware* fw, uint32_t t_us, QlTelemetryWire* out);
/* Authenticated frames (auth.h; v2 only): from now on only frames sealed with `key` and a
 * counter above `floor` (then above the highest accepted) are taken. ql_fw_auth_from_record
 * does it from the EEPROM record (auth.h) and returns false, leaving auth off, if the record
 * is not valid (erased EEPROM: an unprovisioned vehicle stays unauthenticated). */
void ql_fw_set_auth(QlFirmware* fw, const uint8_t key[QL_MAC_KEY_LEN], uint32_t floor);
bool ql_fw_auth_from_record(QlFirmware* fw, const uint8_t rec[QL_AUTH_RECORD_LEN]);
const QlCounters* ql_fw_counters(const QlFirmware* fw);
static inline const float* ql_fw_step(QlFirmware* fw, uint32_t t_us, const QlImuSample* imu) {
    return ql_ap_step(&fw->ap, t_us, imu);
}

/* Quantisation as groundstation/protocol/scaling.py: round half up, then clamp or wrap. */
int32_t ql_q_clamped(float x, float scale, int32_t lo, int32_t hi);
int16_t ql_q_wrapped_angle(float x_rad, int32_t counts_per_deg);
int16_t ql_q_clamped_angle(float x_rad, int32_t counts_per_deg, float limit_deg);

#endif
