/* The simavr harnesses' cycle counter (ATmega2560): Timer1 at clk/1, extended to 32 bits by
 * its overflow interrupt. A measured section is bracketed by two `cycles()` reads; subtract
 * the bracket's own cost, which `bench_start` measures empty and returns. One program includes
 * this once (it defines the Timer1 overflow ISR). */
#ifndef QL_BENCH_CYCLE_TIMER_H
#define QL_BENCH_CYCLE_TIMER_H

#include <avr/interrupt.h>
#include <avr/io.h>
#include <stdint.h>

static volatile uint16_t bench_ovf;
ISR(TIMER1_OVF_vect) { bench_ovf++; }

static inline uint32_t cycles(void) {
    uint8_t sreg = SREG;
    cli();
    uint16_t lo = TCNT1;
    uint16_t hi = bench_ovf;
    if ((TIFR1 & _BV(TOV1)) && lo < 0x8000u) hi++; /* overflow pending, not yet counted */
    SREG = sreg;
    return ((uint32_t)hi << 16) | lo;
}

/* UART0 on (TX only, the fastest rate: simavr prints it), Timer1 at clk/1 with its overflow
 * interrupt, interrupts on; the cost of an empty bracket [cycles] */
static inline uint32_t bench_start(void) {
    UBRR0 = 0;
    UCSR0B = _BV(TXEN0);
    TCCR1A = 0;
    TCCR1B = _BV(CS10);
    TIMSK1 = _BV(TOIE1);
    sei();
    uint32_t a = cycles(), b = cycles();
    return b - a;
}

#endif
