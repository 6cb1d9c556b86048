/* UART0 output for the simavr harnesses (simavr prints what UART0 sends): blocking, no
 * interrupts, no Arduino core. `kv` writes " key=value", the lines the Python side parses. */
#ifndef QL_BENCH_UART0_H
#define QL_BENCH_UART0_H

#include <avr/io.h>
#include <stdint.h>

static inline void putc0(char c) {
    while (!(UCSR0A & _BV(UDRE0))) {
    }
    UDR0 = (uint8_t)c;
}
static inline void puts0(const char* s) {
    while (*s) putc0(*s++);
}
static inline void putu(uint32_t v) {
    char b[11];
    uint8_t n = 0;
    do {
        b[n++] = (char)('0' + v % 10);
        v /= 10;
    } while (v);
    while (n) putc0(b[--n]);
}
static inline void kv(const char* k, uint32_t v) {
    putc0(' ');
    puts0(k);
    putc0('=');
    putu(v);
}

#endif
