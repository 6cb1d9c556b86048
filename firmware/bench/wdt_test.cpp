/* Watchdog proof under simavr (ATmega2560 @ 16 MHz): the firmware's board/watchdog.o, linked
 * into a small harness with no Arduino core (make wdt-test -> build/avr/wdt_test.elf).
 *
 * simavr models the WDT in system-reset mode, MCUSR's PORF (at power-up) and WDRF, the
 * forced-on watchdog after a WDT reset (WDE set, 16 ms), and keeps SRAM across its resets, so
 * the run is a chain of boots that share a .noinit record. Every boot prints the cause
 * (reset_cause()), MCUSR as main() finds it (must be 0: ql_wdt_init3 cleared it) and WDTCSR as
 * .init2 found it, before ql_wdt_init3 ran.
 *   boot 1, power-on: cause PORF. Jump to 0 (a restart that sets no MCUSR flag).
 *   boot 2, jump: cause must be 0, not a stale PORF. wdt_start(); 100 iterations of a 5 ms
 *     loop, each ending in wdt_kick() (500 ms kicked, ~8x the timeout: no reset). Then the
 *     kicks stop: a simulated hang in a busy loop that keeps copying Timer1 (clk/64 = 4 us,
 *     restarted at the last kick) to .noinit.
 *   boot 3, watchdog: cause WDRF, the hang-to-reset time from that copy. Then 200 ms without a
 *     kick and without wdt_start(): only possible because ql_wdt_init3 disabled the watchdog
 *     that WDRF forces on (no reset loop). Jump to 0.
 *   boot 4, jump: cause must be 0, not a stale WDRF. End (cli + sleep: simavr exits).
 * A fifth boot means a reset loop: reported as reset_loop=1, and the run ends.
 * Output: "QL_WDT k=v" lines on UART0 (tests/firmware/test_firmware_watchdog.py parses them).
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "../board/watchdog.h"
#include "uart0.h"

#define MAGIC 0x5157u
#define KICKS 100u
#define KICK_PERIOD_CYCLES 80000UL /* 5 ms at 16 MHz: one 200 Hz loop period */
#define TICK_US 4u                 /* Timer1 at clk/64 */

struct Record {
    uint16_t magic;
    uint8_t phase; /* what this boot does: 0 power-on, 1 kick + hang, 2 after the WDT reset,
                      3 after the second jump */
    uint8_t boots;
    uint16_t kicks;        /* completed kicked iterations (a reset while kicked leaves < KICKS) */
    uint16_t kick_gap_max; /* Timer1 ticks between two kicks */
    uint16_t hang_ticks;   /* Timer1 ticks since the last kick, last copy before the reset */
    uint8_t hang_ovf;      /* Timer1 overflowed during the hang (262 ms): the copy is invalid */
};
static Record rec __attribute__((section(".noinit")));
static uint8_t wdtcsr_at_boot __attribute__((section(".noinit")));

/* Harness only: WDTCSR before the firmware's .init3 hook touches it (.init2 runs after the
 * C runtime's own .init2, which sets r1 and the stack). */
extern "C" void wdt_test_init2(void) __attribute__((naked, used, section(".init2")));
extern "C" void wdt_test_init2(void) { wdtcsr_at_boot = WDTCSR; }

static void restart(void) { /* jump to the reset vector: no hardware reset, no MCUSR flag */
    puts0("\n");
    __builtin_avr_delay_cycles(20000);
    cli();
    __asm__ __volatile__("jmp 0");
}
static void end(void) {
    puts0("\n");
    __builtin_avr_delay_cycles(20000); /* let the last byte leave the UART */
    cli();
    sleep_cpu(); /* simavr: sleeping with interrupts off ends the run */
}

int main(void) {
    uint8_t cause = reset_cause();
    uint8_t wd = wdtcsr_at_boot;
    UBRR0 = 0;
    UCSR0B = _BV(TXEN0);
    TCCR1A = 0;
    TCCR1B = _BV(CS11) | _BV(CS10); /* clk/64: 4 us ticks, 262 ms to overflow */
    if (rec.magic != MAGIC) {       /* first boot: SRAM content undefined */
        rec.magic = MAGIC;
        rec.phase = 0;
        rec.boots = 0;
    }
    rec.boots++;
    puts0("QL_WDT");
    kv("boot", rec.boots);
    kv("phase", rec.phase);
    kv("cause", cause);
    kv("code", reset_cause_code()); /* what telemetry reports (QL_RESET_*) */
    if (rec.boots == 1) {           /* the mapping of flag combinations, on the AVR build */
        kv("code_por_bor", reset_code_of(_BV(PORF) | _BV(BORF)));
        kv("code_por_ext", reset_code_of(_BV(PORF) | _BV(EXTRF)));
        kv("code_wd_bor", reset_code_of(_BV(WDRF) | _BV(BORF)));
        kv("code_bor", reset_code_of(_BV(BORF)));
        kv("code_bor_ext", reset_code_of(_BV(BORF) | _BV(EXTRF)));
        kv("code_ext", reset_code_of(_BV(EXTRF)));
        kv("code_jtag", reset_code_of(_BV(JTRF)));
    }
    kv("mcusr_now", MCUSR); /* ql_wdt_init3 cleared it */
    kv("wdtcsr_boot", wd);  /* before ql_wdt_init3 */
    kv("wdtcsr_now", WDTCSR);
    kv("timeout_ms", QL_WDT_TIMEOUT_MS);
    kv("wdto", QL_WDT_TIMEOUT);
    if (rec.boots > 4) { /* more boots than the chain has: a reset loop (the test fails) */
        kv("reset_loop", 1);
        end();
    }

    switch (rec.phase) {
    case 0: /* power-on */
        rec.phase = 1;
        restart();
        break;
    case 1: { /* kicked, then hung */
        rec.phase = 2;
        rec.kicks = 0;
        rec.kick_gap_max = 0;
        wdt_start();
        TCNT1 = 0;
        uint16_t last = 0;
        uint32_t kicked = 0;
        for (uint16_t i = 0; i < KICKS; i++) {
            __builtin_avr_delay_cycles(KICK_PERIOD_CYCLES); /* one loop iteration's work */
            wdt_kick();
            uint16_t now = TCNT1;
            uint16_t gap = (uint16_t)(now - last);
            last = now;
            kicked += gap;
            if (gap > rec.kick_gap_max) rec.kick_gap_max = gap;
            rec.kicks = i + 1; /* a reset while kicked would leave fewer */
        }
        kv("kicks", rec.kicks);
        kv("kicked_us", kicked * TICK_US);
        kv("kick_gap_max_us", (uint32_t)rec.kick_gap_max * TICK_US);
        puts0("\n");
        __builtin_avr_delay_cycles(20000); /* the line is out before the hang starts */
        rec.hang_ticks = 0;
        rec.hang_ovf = 0;
        TIFR1 = _BV(TOV1);
        wdt_kick(); /* the last kick */
        TCNT1 = 0;
        for (;;) { /* the hang: no more kicks */
            rec.hang_ticks = TCNT1;
            if (TIFR1 & _BV(TOV1)) rec.hang_ovf = 1;
        }
    }
    case 2: /* after the watchdog reset */
        kv("kicks", rec.kicks);
        kv("hang_us", (uint32_t)rec.hang_ticks * TICK_US);
        kv("hang_ovf", rec.hang_ovf);
        /* no wdt_start(): a watchdog still on (forced by WDRF, 16 ms) would reset us here */
        for (uint8_t i = 0; i < 40; i++) __builtin_avr_delay_cycles(KICK_PERIOD_CYCLES);
        kv("survived_us", 40UL * 5000UL);
        rec.phase = 3;
        restart();
        break;
    default: /* after the second jump */
        kv("done", 1);
        end();
    }
    return 0;
}
