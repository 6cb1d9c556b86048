#include "mac.h"

#include <string.h>

static inline uint32_t ld32(const uint8_t* p) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    uint32_t v; /* AVR and x86: the bytes are the word (4 loads instead of shifts and ors) */
    memcpy(&v, p, 4);
    return v;
#else
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
#endif
}
static inline void st32(uint8_t* p, uint32_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}
/* Rotations built from what an 8-bit AVR does cheaply: avr-gcc turns a 32-bit rotation by 5,
 * 7 or 13 into two shift loops (~7 cycles per bit each way, ~10,000 cycles for Chaskey-12),
 * but rotations by 8 and 16 into register moves and a one-bit rotation into 4 shifts and a
 * carry. So rotl 5 = rotl 8 then rotr 3 x 1, rotl 7 = rotl 8 then rotr 1, rotl 13 = rotl 16
 * then rotr 3 x 1 (bench/mac_bench.cpp measures it). Same values on every host. */
static inline uint32_t rotl8(uint32_t x) { return (x << 8) | (x >> 24); }
static inline uint32_t rotl16(uint32_t x) { return (x << 16) | (x >> 16); }
static inline uint32_t rotr1(uint32_t x) {
    uint32_t r = x >> 1;
    if (x & 1u) r |= 0x80000000ul;
    return r;
}
static inline uint32_t rotl5(uint32_t x) { return rotr1(rotr1(rotr1(rotl8(x)))); }
static inline uint32_t rotl7(uint32_t x) { return rotr1(rotl8(x)); }
static inline uint32_t rotl13(uint32_t x) { return rotr1(rotr1(rotr1(rotl16(x)))); }

/* ------------------------------------------------------------------ Chaskey */
static void times_two(uint32_t out[4], const uint32_t in[4]) {
    uint32_t c = (in[3] >> 31) ? 0x87u : 0u;
    out[3] = (in[3] << 1) | (in[2] >> 31);
    out[2] = (in[2] << 1) | (in[1] >> 31);
    out[1] = (in[1] << 1) | (in[0] >> 31);
    out[0] = (in[0] << 1) ^ c;
}

void ql_chaskey_schedule(QlChaskeyKey* key, const uint8_t raw[QL_MAC_KEY_LEN]) {
    for (uint8_t i = 0; i < 4; i++) key->k[i] = ld32(raw + 4 * i);
    times_two(key->k1, key->k);
    times_two(key->k2, key->k1);
}

static void permute(uint32_t v[4], uint8_t rounds) {
    uint32_t v0 = v[0], v1 = v[1], v2 = v[2], v3 = v[3];
    for (uint8_t r = 0; r < rounds; r++) {
        v0 += v1; v1 = rotl5(v1); v1 ^= v0; v0 = rotl16(v0);
        v2 += v3; v3 = rotl8(v3); v3 ^= v2;
        v0 += v3; v3 = rotl13(v3); v3 ^= v0;
        v2 += v1; v1 = rotl7(v1); v1 ^= v2; v2 = rotl16(v2);
    }
    v[0] = v0, v[1] = v1, v[2] = v2, v[3] = v3;
}

void ql_chaskey(const QlChaskeyKey* key, uint8_t rounds, const uint8_t* m, size_t n,
                uint8_t tag[QL_CHASKEY_TAG_LEN]) {
    uint32_t v[4] = {key->k[0], key->k[1], key->k[2], key->k[3]};
    /* every block but the last: xor in, permute */
    while (n > 16) {
        for (uint8_t i = 0; i < 4; i++) v[i] ^= ld32(m + 4 * i);
        permute(v, rounds);
        m += 16;
        n -= 16;
    }
    /* the last block: whole (xor K1) or padded with 0x01 0x00... (xor K2); empty = padded */
    uint8_t last[16];
    const uint32_t* l = key->k1;
    if (n == 16) {
        memcpy(last, m, 16);
    } else {
        memset(last, 0, sizeof last);
        memcpy(last, m, n);
        last[n] = 0x01;
        l = key->k2;
    }
    for (uint8_t i = 0; i < 4; i++) v[i] ^= ld32(last + 4 * i) ^ l[i];
    permute(v, rounds);
    for (uint8_t i = 0; i < 4; i++) st32(tag + 4 * i, v[i] ^ l[i]);
}

/* ------------------------------------------------------------------ SipHash-2-4 */
static inline uint64_t ld64(const uint8_t* p) { return (uint64_t)ld32(p) | ((uint64_t)ld32(p + 4) << 32); }
/* 64-bit rotations by constants (avr-gcc's uint64 shifts are library calls; the comparison
 * in PROTOCOL.md is with this straightforward form). */
#define ROTL64(x, b) ((uint64_t)(((x) << (b)) | ((x) >> (64 - (b)))))

static void sipround(uint64_t v[4], uint8_t n) {
    for (uint8_t i = 0; i < n; i++) {
        v[0] += v[1]; v[1] = ROTL64(v[1], 13); v[1] ^= v[0]; v[0] = ROTL64(v[0], 32);
        v[2] += v[3]; v[3] = ROTL64(v[3], 16); v[3] ^= v[2];
        v[0] += v[3]; v[3] = ROTL64(v[3], 21); v[3] ^= v[0];
        v[2] += v[1]; v[1] = ROTL64(v[1], 17); v[1] ^= v[2]; v[2] = ROTL64(v[2], 32);
    }
}

uint64_t ql_siphash24(const uint8_t key[QL_MAC_KEY_LEN], const uint8_t* m, size_t n) {
    uint64_t k0 = ld64(key), k1 = ld64(key + 8);
    uint64_t v[4] = {k0 ^ 0x736f6d6570736575ull, k1 ^ 0x646f72616e646f6dull, k0 ^ 0x6c7967656e657261ull,
                     k1 ^ 0x7465646279746573ull};
    uint64_t b = (uint64_t)(n & 0xFF) << 56;
    for (; n >= 8; n -= 8, m += 8) {
        uint64_t w = ld64(m);
        v[3] ^= w;
        sipround(v, 2);
        v[0] ^= w;
    }
    for (uint8_t i = 0; i < n; i++) b |= (uint64_t)m[i] << (8 * i);
    v[3] ^= b;
    sipround(v, 2);
    v[0] ^= b;
    v[2] ^= 0xFF;
    sipround(v, 4);
    return v[0] ^ v[1] ^ v[2] ^ v[3];
}

bool ql_mac_equal(const uint8_t* a, const uint8_t* b, uint8_t n) {
    uint8_t d = 0;
    for (uint8_t i = 0; i < n; i++) d |= (uint8_t)(a[i] ^ b[i]);
    return d == 0;
}
