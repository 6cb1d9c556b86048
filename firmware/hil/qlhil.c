/* qlhil: the APM 2.6 board around simavr's ATmega2560. See qlhil.h.
 *
 * This file: ELF load, the chip lifecycle (resets), the exported API. The board models are in
 * mpu6000.c, spi.c, esc.c and uart.c (shared state: hil_internal.h).
 *
 * simavr 1.6 (Debian libsimavr-dev) facts this file relies on, each checked in its source
 * (buserror/simavr, tag v1.6); the SPI's and the timers' are in spi.c and esc.c:
 *  - avr_watchdog sets WDRF (and forces WDE) in its reset callback; the harness checks MCUSR
 *    after every watchdog reset and sets WDRF if it is missing (counted in the stats).
 *  - avr_reset clears every I/O register (including the PINx the board drives) and every
 *    cycle timer: the board's inputs are driven again and its timers re-armed after a reset.
 *  - avr_init sets PORF.
 *  - avr_extint polls a low INTn pin every cycle while ISCn selects the low level (the reset
 *    value), whether or not the interrupt is enabled in EIMSK: with the MPU-6000's DRDY low on
 *    INT6 between samples that was 25 % of the run time (0.6x real time instead of 2x). The
 *    harness turns simavr's "strict" level triggering off (avr_extint_set_strict_lvl_trig):
 *    a low-level INTn then fires once per falling edge instead of repeatedly while low. The
 *    flight firmware polls DRDY (no external interrupt enabled), so nothing it does changes.
 */
#include "hil_internal.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <avr_eeprom.h>
#include <avr_extint.h>
#include <avr_ioport.h>
#include <avr_timer.h>
#include <avr_uart.h>
#include <sim_cycle_timers.h>
#include <sim_elf.h>

/* ------------------------------------------------------------- logger */
static void logger(avr_t* avr, const int level, const char* fmt, va_list ap) {
    if (!avr || level > LOG_WARNING) return;
    qlhil_t* h = (qlhil_t*)avr->custom.data;
    if (!h) return;
    char line[256];
    int n = vsnprintf(line, sizeof line, fmt, ap);
    if (n <= 0) return;
    if ((size_t)n >= sizeof line) n = sizeof line - 1;
    if (h->log_len + (size_t)n >= LOG_CAP) h->log_len = 0; /* keep the newest */
    memcpy(h->log + h->log_len, line, (size_t)n);
    h->log_len += (size_t)n;
}
/* ------------------------------------------------------------- resets */
static void hil_io_reset(avr_io_t* io) {
    qlhil_t* h = (qlhil_t*)io; /* io is the first member */
    h->reset_pending = 1;
    h->reset_cause = (h->wdt && h->wdt->reset_context.wdrf) ? QLHIL_RESET_WATCHDOG
                                                            : QLHIL_RESET_OTHER;
}

static void drive_inputs(qlhil_t* h) {
    avr_raise_irq(h->usb_irq, h->b.usb_mux_level);
    drive_drdy(h, h->drdy_level);
}

/* after avr_reset (called from avr_run): the chip's I/O registers and cycle timers are gone;
 * the board (MPU-6000 included: it has its own supply) is not reset */
static void post_reset(qlhil_t* h) {
    h->reset_pending = 0;
    h->st.resets++;
    if (h->n_resets < 64) {
        h->reset_cyc[h->n_resets] = h->avr->cycle;
        h->reset_kind[h->n_resets] = h->reset_cause;
        h->n_resets++;
    }
    uint8_t* mcusr = &h->avr->data[h->b.mcusr];
    if (h->reset_cause == QLHIL_RESET_WATCHDOG && !(*mcusr & (1u << h->b.mcusr_wdrf_bit))) {
        *mcusr |= (uint8_t)(1u << h->b.mcusr_wdrf_bit);
        h->st.wdrf_set_by_harness++;
    }
    drive_inputs(h);
    h->spi_busy = 0;
    if (h->in_txn) mpu_end_txn(h);
    if (h->clock_on) {
        double now = (double)h->avr->cycle;
        while (h->next <= now) h->next += h->period;
        avr_cycle_timer_register(h->avr, (avr_cycle_count_t)llround(h->next - now), mpu_tick, h);
    }
    if (h->pulse_on) {
        h->pulse_on = 0;
        mpu_update_int(h, 0);
    }
    h->feeding = 0;
    uart_start_feed(h);
    for (int k = 0; k < QLHIL_N_ESC; k++) {
        h->esc[k].has_rise = 0; /* a pulse cut by the reset is not a pulse */
        h->esc[k].oc_level = 0;
        esc_eval(h, &h->esc[k]);
    }
}

/* ------------------------------------------------------------- API */
int qlhil_abi_version(void) { return QLHIL_ABI_VERSION; }

#define FAIL(...)                                   \
    do {                                            \
        if (err && errlen) snprintf(err, errlen, __VA_ARGS__); \
        goto fail;                                  \
    } while (0)

typedef struct {
    qlhil_t h;
    esc_ref_t refs[QLHIL_N_ESC];
} qlhil_alloc_t;

/* A sleeping chip (SLEEP instruction) jumps to its next cycle timer. simavr's raw-mode sleep
 * callback would then usleep() to keep pace with the wall clock; the harness owns the clock
 * (lockstep and its own real-time pacing), so sleeping costs no host time here. */
static void sleep_skip(avr_t* avr, avr_cycle_count_t how_long) {
    (void)avr;
    (void)how_long;
}

/* the end of a run_until step, so that a sleep never jumps past it */
static avr_cycle_count_t step_end(avr_t* avr, avr_cycle_count_t when, void* param) {
    (void)avr;
    (void)when;
    (void)param;
    return 0;
}

qlhil_t* qlhil_new(const char* elf, const qlhil_board_t* b, char* err, size_t errlen) {
    avr_global_logger_set(logger);
    qlhil_alloc_t* a = NULL;
    qlhil_t* h = NULL;
    elf_firmware_t* fw = NULL;
    if (!b || b->abi_version != QLHIL_ABI_VERSION) FAIL("board map ABI version mismatch");
    if (!port_valid(b, b->mpu_cs_port, b->mpu_cs_bit) ||
        !port_valid(b, b->mpu_drdy_port, b->mpu_drdy_bit) ||
        !port_valid(b, b->usb_mux_port, b->usb_mux_bit) || !b->radio_baud || !b->cpu_hz)
        FAIL("board map: invalid MPU/USB pin or rate");
    a = (qlhil_alloc_t*)calloc(1, sizeof *a);
    fw = (elf_firmware_t*)calloc(1, sizeof *fw);
    if (!a || !fw) FAIL("out of memory");
    h = &a->h;
    h->b = *b;
    if (elf_read_firmware(elf, fw) != 0) FAIL("simavr could not read the ELF %s", elf);
    if (fw->mmcu[0] && strcmp(fw->mmcu, b->mcu) != 0)
        FAIL("the ELF's .mmcu section names %s, the board is an %s", fw->mmcu, b->mcu);
    avr_t* avr = avr_make_mcu_by_name(b->mcu);
    if (!avr) FAIL("simavr has no core %s", b->mcu);
    h->avr = avr;
    avr_init(avr);
    avr->sleep = sleep_skip;
    avr->custom.data = h;
    avr->log = LOG_WARNING;
    avr_load_firmware(avr, fw);
    avr->frequency = b->cpu_hz;
    if (!(avr->data[b->mcusr] & (1u << b->mcusr_porf_bit))) {
        avr->data[b->mcusr] |= (uint8_t)(1u << b->mcusr_porf_bit);
        h->st.porf_set_by_harness++;
    }
    for (avr_io_t* io = avr->io_port; io; io = io->next) {
        if (io->kind && !strcmp(io->kind, "spi")) h->spi = (avr_spi_t*)io;
        if (io->kind && !strcmp(io->kind, "watchdog")) h->wdt = (avr_watchdog_t*)io;
    }
    if (!h->spi || h->spi->r_spdr != b->spdr || h->spi->r_spcr != b->spcr)
        FAIL("simavr's SPI is not at the board map's SPDR/SPCR");
    if (!h->wdt) FAIL("simavr's %s has no watchdog", b->mcu);
    {
        avr_io_addr_t io = AVR_DATA_TO_IO(b->spdr);
        if (avr->io[io].w.param != h->spi) FAIL("SPDR write handler is not simavr's SPI");
        avr->io[io].w.c = spdr_write;
        avr->io[io].w.param = h;
    }
    /* simavr 1.6 names the ATmega2560's only SPI '\0' (AVR_SPI_DECLARE): take its IRQ */
    h->spi_in = h->spi->io.irq ? h->spi->io.irq + SPI_IRQ_INPUT : NULL;
    h->uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(b->uart_name), UART_IRQ_INPUT);
    h->uart_out = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(b->uart_name), UART_IRQ_OUTPUT);
    h->drdy_irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(b->mpu_drdy_port), b->mpu_drdy_bit);
    h->cs_irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(b->mpu_cs_port), b->mpu_cs_bit);
    h->usb_irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(b->usb_mux_port), b->usb_mux_bit);
    if (!h->spi_in) FAIL("simavr gave no IRQ for the SPI");
    if (!h->uart_in || !h->uart_out) FAIL("simavr gave no IRQ for UART '%c'", b->uart_name);
    if (!h->drdy_irq || !h->cs_irq || !h->usb_irq)
        FAIL("simavr gave no IRQ for a port pin (MPU CS/DRDY, USB mux)");
    {
        uint32_t f = 0;
        avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS(b->uart_name), &f);
        f &= ~(uint32_t)AVR_UART_FLAG_STDIO; /* bytes are ours, not the console's */
        avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS(b->uart_name), &f);
    }
    avr_irq_register_notify(h->uart_out, uart_tx_hook, h);
    avr_irq_register_notify(h->cs_irq, cs_hook, h);
    for (int k = 0; k < QLHIL_N_ESC; k++) {
        esc_t* e = &h->esc[k];
        if (!port_valid(b, b->esc_port[k], b->esc_bit[k]) || b->esc_channel[k] > 2)
            FAIL("board map: invalid ESC output %d", k + 1);
        uint16_t pin = pin_addr(b, b->esc_port[k]);
        e->ddr = pin + 1;
        e->port = pin + 2;
        e->bit = (uint8_t)b->esc_bit[k];
        e->ch = b->esc_channel[k];
        e->tccra = b->esc_tccra[k];
        e->width_us = NAN;
        e->pin_irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(b->esc_port[k]), b->esc_bit[k]);
        e->oc_irq = avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ(b->esc_timer[k]),
                                  TIMER_IRQ_OUT_COMP + b->esc_channel[k]);
        if (!e->pin_irq || !e->oc_irq) FAIL("simavr gave no IRQ for ESC output %d", k + 1);
        a->refs[k].h = h;
        a->refs[k].k = k;
        avr_irq_register_notify(e->pin_irq, esc_hook_pin, &a->refs[k]);
        avr_irq_register_notify(e->oc_irq, esc_hook_oc, &a->refs[k]);
    }
    for (uint8_t i = 0; i < 8; i++) avr_extint_set_strict_lvl_trig(avr, i, 0);
    h->io.kind = "qlhil";
    h->io.reset = hil_io_reset;
    avr_register_io(avr, &h->io);
    mpu_defaults(h);
    h->sample[3] = 36.53; /* a zero sample (raw words 0) until the first set */
    h->drdy_level = 0;
    drive_inputs(h);
    free(fw); /* avr_load_firmware copied the flash image */
    return h;
fail:
    if (h && h->avr) avr_terminate(h->avr);
    free(a);
    free(fw);
    return NULL;
}

void qlhil_free(qlhil_t* h) {
    if (!h) return;
    if (h->avr) {
        h->avr->custom.data = NULL;
        avr_terminate(h->avr);
    }
    free(h->writes);
    free(h); /* h is the first member of its qlhil_alloc_t */
}

uint64_t qlhil_cycles(const qlhil_t* h) { return h->avr->cycle; }

int qlhil_state(const qlhil_t* h) {
    switch (h->avr->state) {
    case cpu_Running: return QLHIL_RUNNING;
    case cpu_Sleeping: return QLHIL_SLEEPING;
    case cpu_Done: return QLHIL_DONE;
    default: return QLHIL_CRASHED;
    }
}

void qlhil_run_until(qlhil_t* h, uint64_t cycle) {
    avr_t* avr = h->avr;
    if (avr->cycle < cycle) avr_cycle_timer_register(avr, cycle - avr->cycle, step_end, h);
    while (avr->cycle < cycle) {
        int s = avr->state;
        if (s != cpu_Running && s != cpu_Sleeping) { /* crashed or done: time passes, no code */
            avr->cycle = cycle;
            break;
        }
        avr_run(avr);
        if (h->reset_pending) { /* the reset cleared the cycle timers, step_end among them */
            post_reset(h);
            if (avr->cycle < cycle) avr_cycle_timer_register(avr, cycle - avr->cycle, step_end, h);
        }
    }
    avr_cycle_timer_cancel(avr, step_end, h);
}

void qlhil_set_sample_si(qlhil_t* h, const double si[7]) { memcpy(h->sample, si, sizeof h->sample); }

size_t qlhil_uart_write(qlhil_t* h, const uint8_t* data, size_t n) {
    size_t i = 0;
    for (; i < n; i++)
        if (!ring_push(&h->rx, data[i])) {
            h->st.uart_rx_overflow += n - i;
            break;
        }
    uart_start_feed(h);
    return i;
}

size_t qlhil_uart_read(qlhil_t* h, uint8_t* buf, size_t cap) {
    size_t n = 0;
    while (n < cap && ring_pop(&h->tx, &buf[n])) n++;
    return n;
}

size_t qlhil_uart_pending(const qlhil_t* h) { return h->tx.len; }

void qlhil_pulses(const qlhil_t* h, double width_us[4], uint64_t counts[4]) {
    for (int k = 0; k < QLHIL_N_ESC; k++) {
        if (width_us) width_us[k] = h->esc[k].width_us;
        if (counts) counts[k] = h->esc[k].count;
    }
}

uint32_t qlhil_leds(const qlhil_t* h) {
    uint32_t m = 0;
    for (int i = 0; i < QLHIL_N_LED; i++) {
        uint16_t pin = pin_addr(&h->b, h->b.led_port[i]);
        if (!pin) continue;
        uint8_t bit = (uint8_t)h->b.led_bit[i];
        int driven = bit_of(h, pin + 1, bit), level = bit_of(h, pin + 2, bit);
        int on = driven && (h->b.led_active_low ? !level : level);
        if (on) m |= 1u << i;
    }
    return m;
}

size_t qlhil_mpu_writes(const qlhil_t* h, size_t start, uint64_t* cyc, uint8_t* reg, uint8_t* val,
                        size_t cap) {
    for (size_t i = start, j = 0; i < h->n_writes && j < cap; i++, j++) {
        cyc[j] = h->writes[i].cycle;
        reg[j] = h->writes[i].reg;
        val[j] = h->writes[i].val;
    }
    return h->n_writes;
}

size_t qlhil_resets(const qlhil_t* h, uint64_t* cyc, int* cause, size_t cap) {
    for (size_t i = 0; i < h->n_resets && i < cap; i++) {
        cyc[i] = h->reset_cyc[i];
        cause[i] = h->reset_kind[i];
    }
    return h->n_resets;
}

uint8_t qlhil_mpu_reg(const qlhil_t* h, uint8_t reg) { return h->reg[reg & 0x7F]; }

/* The EEPROM's bytes [addr, addr + n), or NULL if the range is not inside it. simavr's EEPROM
 * peripheral checks the range and, given no buffer, hands out its own memory
 * (AVR_IOCTL_EEPROM_GET); its return value is no use: 1.6 returns -1 on success too. */
static uint8_t* eeprom_at(const qlhil_t* h, uint32_t addr, size_t n) {
    if (!n || addr > 0xFFFF || n > 0xFFFF) return NULL;
    avr_eeprom_desc_t d = {.ee = NULL, .offset = (uint16_t)addr, .size = (uint32_t)n};
    avr_ioctl(h->avr, AVR_IOCTL_EEPROM_GET, &d);
    return d.ee;
}

int qlhil_eeprom_write(qlhil_t* h, uint32_t addr, const uint8_t* data, size_t n) {
    uint8_t* ee = eeprom_at(h, addr, n);
    if (!ee) return -1;
    memcpy(ee, data, n);
    return 0;
}

int qlhil_eeprom_read(const qlhil_t* h, uint32_t addr, uint8_t* buf, size_t n) {
    const uint8_t* ee = eeprom_at(h, addr, n);
    if (!ee) return -1;
    memcpy(buf, ee, n);
    return 0;
}

void qlhil_stats(const qlhil_t* h, qlhil_stats_t* out) { *out = h->st; }

size_t qlhil_log(const qlhil_t* h, char* buf, size_t cap) {
    size_t n = h->log_len < cap ? h->log_len : cap;
    memcpy(buf, h->log, n);
    return n;
}

size_t qlhil_step(qlhil_t* h, uint64_t cycle, const double* si, uint8_t* buf, size_t cap,
                  double width_us[4]) {
    if (si) qlhil_set_sample_si(h, si);
    qlhil_run_until(h, cycle);
    qlhil_pulses(h, width_us, NULL);
    return qlhil_uart_read(h, buf, cap);
}