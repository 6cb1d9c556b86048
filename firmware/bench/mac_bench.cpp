/* MAC candidates on the ATmega2560 under simavr (firmware/PROTOCOL.md "Authenticated frames"):
 * cycles of Chaskey-8, Chaskey-12 and SipHash-2-4 over the 16 bytes an authenticated set point
 * covers (id, seq, payload, counter) and the 7 of a command, then ql_auth_check on a whole
 * sealed set-point frame (tag, compare, counter). Timed with bench/cycle_timer.h (Timer1
 * at clk/1 extended by its overflow interrupt, bracket cost subtracted; minimum and maximum of
 * 50 runs each on varying data). Results on UART0 as QL_BENCH key=value lines, parsed by
 * benchmarks/auth_cost.py, which also reads the code sizes from the ELF's symbol table.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "cycle_timer.h"
#include "uart0.h"
#include "../core/auth.h"
#include "../core/mac.h"

static uint32_t overhead;
static volatile uint8_t sink;
static uint8_t msg[16];
static uint8_t tag[QL_CHASKEY_TAG_LEN];
static const uint8_t kKey[QL_MAC_KEY_LEN] = {0x33, 0x34, 0x3D, 0x83, 0x9F, 0x38, 0x9F, 0x00,
                                             0x4F, 0xE6, 0x98, 0x23, 0x39, 0xCF, 0x7A, 0x41};
static QlChaskeyKey key;
static QlAuthRx rx;

struct MinMax {
    uint32_t lo, hi;
};
static void note(MinMax* m, uint32_t c) {
    if (c < m->lo) m->lo = c;
    if (c > m->hi) m->hi = c;
}
static void report(const char* name, const MinMax* m) {
    puts0("\nQL_BENCH");
    putc0(' ');
    puts0(name);
    puts0("_min=");
    putu(m->lo);
    putc0(' ');
    puts0(name);
    puts0("_max=");
    putu(m->hi);
}

int main(void) {
    overhead = bench_start();
    uint32_t a, b;

    MinMax c8 = {0xFFFFFFFFu, 0}, c12 = c8, c12s = c8, sip = c8, sips = c8, chk = c8, sched = c8;
    uint8_t frame[QL_OVERHEAD + QL_LEN_SETPOINT + QL_AUTH_LEN];
    uint8_t payload[QL_LEN_SETPOINT];
    uint8_t accepted = 0;
    ql_chaskey_schedule(&key, kKey);
    ql_auth_init(&rx, kKey, 0);
    for (uint8_t i = 0; i < 50; i++) {
        for (uint8_t k = 0; k < 16; k++) msg[k] = (uint8_t)(i * 31 + k * 7);
        a = cycles();
        ql_chaskey_schedule(&key, kKey);
        b = cycles();
        note(&sched, b - a - overhead);
        a = cycles();
        ql_chaskey(&key, 8, msg, 16, tag);
        b = cycles();
        note(&c8, b - a - overhead);
        a = cycles();
        ql_chaskey(&key, 12, msg, 16, tag);
        b = cycles();
        note(&c12, b - a - overhead);
        a = cycles();
        ql_chaskey(&key, 12, msg, 7, tag);
        b = cycles();
        note(&c12s, b - a - overhead);
        a = cycles();
        uint64_t h = ql_siphash24(kKey, msg, 16);
        b = cycles();
        note(&sip, b - a - overhead);
        a = cycles();
        h ^= ql_siphash24(kKey, msg, 7);
        b = cycles();
        note(&sips, b - a - overhead);
        sink = (uint8_t)(h ^ tag[0]);
        for (uint8_t k = 0; k < QL_LEN_SETPOINT; k++) payload[k] = msg[k];
        uint8_t n = ql_auth_build_frame(&key, QL_ID_SETPOINT, i, payload, sizeof payload, 1000u + i, frame);
        a = cycles();
        uint8_t v = ql_auth_check(&rx, frame, n);
        b = cycles();
        note(&chk, b - a - overhead);
        accepted = (uint8_t)(accepted + (v == QL_AUTH_OK));
    }
    puts0("QL_BENCH");
    kv("f_cpu", F_CPU);
    kv("overhead", overhead);
    kv("accepted", accepted);
    kv("runs", 50);
    report("schedule", &sched);
    report("chaskey8_16", &c8);
    report("chaskey12_16", &c12);
    report("chaskey12_7", &c12s);
    report("siphash_16", &sip);
    report("siphash_7", &sips);
    report("auth_check", &chk);
    puts0("\n");
    __builtin_avr_delay_cycles(20000);
    cli();
    sleep_cpu();
    return 0;
}
