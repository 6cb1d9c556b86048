#include "auth.h"

#include <string.h>
#include "crc16.h"
#include "wire.h"

void ql_auth_init(QlAuthRx* a, const uint8_t key[QL_MAC_KEY_LEN], uint32_t floor) {
    ql_chaskey_schedule(&a->key, key);
    a->highest = floor;
}

/* tag of frame bytes 2 .. 2 + (n_covered) */
static void tag_of(const QlChaskeyKey* key, const uint8_t* covered, uint8_t n, uint8_t tag[QL_CHASKEY_TAG_LEN]) {
    ql_chaskey(key, QL_CHASKEY_ROUNDS, covered, n, tag);
}

uint8_t ql_auth_check(QlAuthRx* a, const uint8_t* f, uint8_t n) {
    /* n = 4 + N + 8 + 2: covered = id, seq, payload, counter = n - 8 bytes from f + 2 */
    uint8_t covered = (uint8_t)(n - QL_CRC_LEN - QL_AUTH_TAG_LEN - 2);
    uint8_t tag[QL_CHASKEY_TAG_LEN];
    tag_of(&a->key, f + 2, covered, tag);
    if (!ql_mac_equal(tag, f + 2 + covered, QL_AUTH_TAG_LEN)) return QL_AUTH_BAD_TAG;
    uint32_t counter = ql_get_u32(f + 2 + covered - QL_AUTH_COUNTER_LEN);
    if (counter <= a->highest) return QL_AUTH_STALE;
    a->highest = counter;
    return QL_AUTH_OK;
}

uint8_t ql_auth_build_frame(const QlChaskeyKey* key, uint8_t id, uint8_t seq, const uint8_t* payload,
                            uint8_t len, uint32_t counter, uint8_t* out) {
    out[0] = QL_SYNC;
    out[1] = (uint8_t)(len + QL_AUTH_LEN);
    out[2] = (uint8_t)(id | QL_AUTH_FLAG);
    out[3] = seq;
    if (len) memcpy(out + 4, payload, len);
    ql_put_u32(out + 4 + len, counter);
    uint8_t tag[QL_CHASKEY_TAG_LEN];
    tag_of(key, out + 2, (uint8_t)(2 + len + QL_AUTH_COUNTER_LEN), tag);
    memcpy(out + 8 + len, tag, QL_AUTH_TAG_LEN);
    uint8_t n = (uint8_t)(8 + len + QL_AUTH_TAG_LEN);
    ql_put_u16(out + n, ql_crc16(out + 1, (size_t)(n - 1)));
    return (uint8_t)(n + QL_CRC_LEN);
}

bool ql_auth_record_parse(const uint8_t rec[QL_AUTH_RECORD_LEN], uint8_t key[QL_MAC_KEY_LEN], uint32_t* floor) {
    if (memcmp(rec, "QLA1", 4) != 0) return false;
    if (ql_crc16(rec, QL_AUTH_RECORD_LEN - 2) != ql_get_u16(rec + QL_AUTH_RECORD_LEN - 2)) return false;
    memcpy(key, rec + 4, QL_MAC_KEY_LEN);
    *floor = ql_get_u32(rec + 4 + QL_MAC_KEY_LEN);
    return true;
}
