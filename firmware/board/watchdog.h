/* Hardware watchdog (the AVR WDT in system-reset mode) and the cause of the last reset.
 *
 * A hung loop() would otherwise leave Timer1/Timer4 sending the last ESC pulses: the vehicle
 * would fly on at the last throttle. With the watchdog, a loop that stops completing
 * iterations resets the MCU after QL_WDT_TIMEOUT_MS. A reset puts every pin in its reset state
 * (DDR = 0: the ESC outputs become high-impedance inputs, no more pulses, and an ESC that
 * loses its signal stops the motor), and the firmware then boots as after power-up:
 * esc_init() at pulse_off, disarmed, a fresh level calibration. A hang therefore ends as a
 * motors-off fall, like the last failsafe stage, not as a fly-away.
 *
 * Timeout: WDTO_60MS (8K cycles of the 128 kHz watchdog oscillator, 64 ms nominal). The loop
 * kicks once per completed 5 ms iteration; the longest legitimate gap between two kicks is one
 * LOOP_TIMEOUT_US (7.5 ms, no DRDY) plus one worst period (~3.2 ms measured, bench/) plus the
 * UART/Timer0 ISRs, about 11 ms: 64 ms is ~6x that, which leaves room for the oscillator's
 * uncalibrated spread (it varies with Vcc and temperature) without a spurious reset. WDTO_30MS
 * would leave only ~3x; WDTO_120MS would double the time the motors run on after a hang for no
 * gain (64 ms at the last throttle: 6 cm at 1 m/s).
 *
 * Boot: ql_wdt_init3() runs in .init3 (after the stack and r1 are set up, before .data/.bss
 * and constructors): it copies MCUSR to a .noinit byte, clears MCUSR and disables the
 * watchdog. After a watchdog reset the WDT stays enabled at its shortest timeout (WDRF forces
 * WDE, 16 ms); without this the C runtime and setup() (200 ms of MPU-6000 delays) would be reset
 * again and again. Clearing MCUSR makes the next reset's cause fresh, not stale.
 * setup() calls wdt_start() at its end: setup() runs with the ESCs already at pulse_off, so a
 * hang there cannot fly away; the watchdog covers the flight loop.
 * Note: an old stk500v2 bootloader that does not clear WDRF/disable the WDT itself can still
 * loop *in the bootloader* after a watchdog reset (before this code runs); the motors are off
 * either way (pins in reset state), but the board then needs a power cycle.
 */
#ifndef QL_WATCHDOG_H
#define QL_WATCHDOG_H

#include <avr/io.h>
#include <avr/wdt.h>
#include <stdint.h>

#include "../core/ql_protocol_gen.h"

#define QL_WDT_TIMEOUT WDTO_60MS
#define QL_WDT_TIMEOUT_MS (16u << QL_WDT_TIMEOUT) /* nominal: 2K << WDP cycles at 128 kHz */

/* Enable the watchdog (system reset after QL_WDT_TIMEOUT_MS without a kick). */
void wdt_start(void);
/* Once per completed loop iteration: proves the loop ran. One `wdr` instruction. */
static inline void wdt_kick(void) { wdt_reset(); }
/* MCUSR as it was at the last reset: _BV(PORF), _BV(EXTRF), _BV(BORF), _BV(WDRF), _BV(JTRF);
 * 0 if the code was restarted without a hardware reset (a jump to 0). */
uint8_t reset_cause(void);
static inline bool reset_by_watchdog(void) { return (reset_cause() & _BV(WDRF)) != 0; }
/* The cause telemetry reports (QL_RESET_*, core/ql_protocol_gen.h; flags bits 3-4). Several
 * MCUSR bits can be set at once (this code clears them at every boot, so they are this
 * reset's): a power-up explains the others (with the brown-out detector fused on, Vcc ramping
 * up through its level sets BORF as well as PORF; a reset pin held during it sets EXTRF), so
 * PORF wins; then WDRF (the firmware hung) > BORF (the supply sagged, not to zero) > EXTRF
 * (the reset pin). JTRF alone and no bit at all (a jump to 0) report power-on. */
static inline uint8_t reset_code_of(uint8_t r) {
    if (r & _BV(PORF)) return QL_RESET_POWER_ON;
    if (r & _BV(WDRF)) return QL_RESET_WATCHDOG;
    if (r & _BV(BORF)) return QL_RESET_BROWN_OUT;
    if (r & _BV(EXTRF)) return QL_RESET_EXTERNAL;
    return QL_RESET_POWER_ON;
}
static inline uint8_t reset_cause_code(void) { return reset_code_of(reset_cause()); }

#endif
