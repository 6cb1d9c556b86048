#include "watchdog.h"

/* Not cleared by the C runtime (.noinit): written in .init3 before .bss is zeroed. */
static uint8_t s_reset_cause __attribute__((section(".noinit")));

/* avr-libc's early-boot hook: naked (no prologue, no ret; execution falls through to .init4),
 * placed in .init3, which the linker script keeps and runs before main(). */
extern "C" void ql_wdt_init3(void) __attribute__((naked, used, section(".init3")));
extern "C" void ql_wdt_init3(void) {
    s_reset_cause = MCUSR;
    MCUSR = 0; /* WDRF must be cleared before WDE can be */
    wdt_disable();
}

void wdt_start(void) { wdt_enable(QL_WDT_TIMEOUT); }

uint8_t reset_cause(void) { return s_reset_cause; }
