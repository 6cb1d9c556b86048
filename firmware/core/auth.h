/* Authenticated v2 frames (firmware/PROTOCOL.md "Authenticated frames"; the twin and the
 * ground: groundstation/protocol/auth.py). Optional per vehicle: a decoder without an auth
 * context (the default) behaves exactly as before.
 *
 * An authenticated frame is a v2 frame of a known id with QL_AUTH_FLAG set in its id byte and
 * 8 bytes after the payload: a uint32 counter and the first 4 bytes of a Chaskey-12 tag.
 *
 *   sync | len = N+8 | id|0x80 | seq | payload (N) | counter (4, LE) | tag (4) | crc (2)
 *
 * The tag covers bytes 2 .. 7+N (id, seq, payload, counter: one 16-byte Chaskey block for a
 * set point) under the vehicle's own radio key, which is derived from the key file and the
 * vehicle's name (so a frame for quad1 does not verify on quad2). The length byte is implied
 * by the id (the decoder checks it), the CRC still catches noise first. A frame is accepted
 * when its tag verifies and its counter is above the highest accepted so far (kept in RAM,
 * starting from the floor provisioned with the key).
 */
#ifndef QL_AUTH_H
#define QL_AUTH_H

#include <stddef.h>
#include <stdint.h>
#include "mac.h"
#include "wire.h"

#define QL_AUTH_FLAG 0x80
#define QL_AUTH_COUNTER_LEN 4
#define QL_AUTH_TAG_LEN 4
#define QL_AUTH_LEN (QL_AUTH_COUNTER_LEN + QL_AUTH_TAG_LEN)

enum QlAuthVerdict { QL_AUTH_OK = 0, QL_AUTH_BAD_TAG = 1, QL_AUTH_STALE = 2 };

/* The vehicle's side: its key and the highest counter accepted since boot. */
struct QlAuthRx {
    QlChaskeyKey key;
    uint32_t highest;
};

void ql_auth_init(QlAuthRx* a, const uint8_t key[QL_MAC_KEY_LEN], uint32_t floor);
/* Check an authenticated frame (from its sync byte; n bytes with the CRC, already checked):
 * the tag first (a forgery is BAD_TAG whatever its counter), then the counter (a replay is
 * STALE). On OK the counter becomes the highest accepted. */
uint8_t ql_auth_check(QlAuthRx* a, const uint8_t* frame, uint8_t n);
/* Build an authenticated frame (the ground's side; tests and benches): out needs
 * QL_OVERHEAD + len + QL_AUTH_LEN bytes; returns the frame length. */
uint8_t ql_auth_build_frame(const QlChaskeyKey* key, uint8_t id, uint8_t seq, const uint8_t* payload,
                            uint8_t len, uint32_t counter, uint8_t* out);

/* The key record in the vehicle's EEPROM (written at flash time, PROTOCOL.md):
 *   "QLA1" | radio key (16) | counter floor (uint32 LE) | CRC-16/CCITT-FALSE of the 24 bytes before */
#define QL_AUTH_RECORD_LEN 26
#define QL_AUTH_RECORD_ADDR 0
/* true and the key and floor if rec holds a valid record (erased EEPROM, 0xFF.., is not one) */
bool ql_auth_record_parse(const uint8_t rec[QL_AUTH_RECORD_LEN], uint8_t key[QL_MAC_KEY_LEN], uint32_t* floor);

#endif
