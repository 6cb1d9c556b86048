/* Message authentication codes for the radio link (firmware/PROTOCOL.md "Authenticated frames").
 *
 * Two candidates, both with 128-bit keys, measured on the ATmega2560 (bench/mac_bench.cpp):
 * - Chaskey (Mouha et al., 2014): 32-bit add-rotate-xor on a 128-bit state, one permutation
 *   per 16-byte block. The link uses it (ql_chaskey with QL_CHASKEY_ROUNDS). The rounds are
 *   a parameter: 8 is the original Chaskey (its reference test vectors), 12 is Chaskey-12 (the
 *   ISO/IEC 29192-6 variant, more margin).
 * - SipHash-2-4 (Aumasson and Bernstein, 2012): 64-bit ARX, 8-byte blocks; the comparison.
 * Portable C (host and AVR); multi-byte values are read and written little-endian whatever the
 * host's byte order. No state outside the arguments.
 */
#ifndef QL_MAC_H
#define QL_MAC_H

#include <stddef.h>
#include <stdint.h>

#define QL_MAC_KEY_LEN 16
#define QL_CHASKEY_TAG_LEN 16
#define QL_CHASKEY_ROUNDS 12

/* A Chaskey key with its two subkeys (K1 = 2K, K2 = 4K in GF(2^128)): 48 bytes. */
struct QlChaskeyKey {
    uint32_t k[4], k1[4], k2[4];
};

void ql_chaskey_schedule(QlChaskeyKey* key, const uint8_t raw[QL_MAC_KEY_LEN]);
/* The full 16-byte tag of m[0..n) (callers truncate: the first bytes are the tag's prefix). */
void ql_chaskey(const QlChaskeyKey* key, uint8_t rounds, const uint8_t* m, size_t n,
                uint8_t tag[QL_CHASKEY_TAG_LEN]);

/* SipHash-2-4 of m[0..n) under key (bytes as in the paper: k0 = key[0..8) little-endian). */
uint64_t ql_siphash24(const uint8_t key[QL_MAC_KEY_LEN], const uint8_t* m, size_t n);

/* Equal in time independent of where the first difference is. */
bool ql_mac_equal(const uint8_t* a, const uint8_t* b, uint8_t n);

#endif
