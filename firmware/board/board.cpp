#include "board.h"

#include <Arduino.h>
#include <avr/sleep.h>
#include "apm26_pins.h"
#include "mpu6000.h"

static uint32_t s_last_tick, s_missed, s_dropped;

void board_init(void) {
    LED_DDR |= _BV(LED_A_BIT) | _BV(LED_B_BIT) | _BV(LED_C_BIT);
    leds_set(true, false, false);
    XBEE_SERIAL.begin(XBEE_BAUD);
    s_last_tick = micros();
}

static inline void led(uint8_t bit, bool on) {
    if (on) LED_PORT &= (uint8_t)~_BV(bit); /* active low */
    else LED_PORT |= _BV(bit);
}

void leds_set(bool a, bool b, bool c) {
    led(LED_A_BIT, a);
    led(LED_B_BIT, b);
    led(LED_C_BIT, c);
}

/* Between iterations the CPU idles (SLEEP_MODE_IDLE: clocks, timers and UARTs run) until an
 * interrupt: the MPU's data-ready edge (INT6), timer0's 1.024 ms tick (micros) or the UART.
 * The pin is checked with interrupts off and `sei; sleep` follow each other (the AVR runs the
 * instruction after SEI before any interrupt), so an edge between check and sleep still wakes
 * it at once. Under simavr a sleeping chip's idle cycles are skipped, not executed: the ELF
 * runs ~2x faster there, its loop unchanged. */
static void idle(void) {
    set_sleep_mode(SLEEP_MODE_IDLE);
    cli();
    if (!mpu_data_ready()) {
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
    }
    sei();
}

bool sched_poll(uint32_t* t_us, bool* drdy) {
    uint32_t now = micros();
    bool ready = mpu_data_ready();
    if (!ready && now - s_last_tick < LOOP_TIMEOUT_US) {
        idle();
        return false;
    }
    if (!ready) s_missed++;
    s_last_tick = now;
    *t_us = now;
    *drdy = ready;
    return true;
}

uint32_t sched_missed(void) { return s_missed; }

size_t uart_read(uint8_t* buf, size_t cap) {
    size_t n = 0;
    while (n < cap && XBEE_SERIAL.available() > 0) buf[n++] = (uint8_t)XBEE_SERIAL.read();
    return n;
}

size_t uart_write(const uint8_t* buf, size_t n) {
    if (!n) return 0;
    if ((size_t)XBEE_SERIAL.availableForWrite() < n) { /* never block the control loop */
        s_dropped++;
        return 0;
    }
    return XBEE_SERIAL.write(buf, n);
}

uint32_t uart_dropped(void) { return s_dropped; }
