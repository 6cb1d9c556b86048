/* qlhil: the APM 2.6 board around simavr's ATmega2560. See qlhil.h.
 *
 * simavr 1.6 (Debian libsimavr-dev) facts this file relies on, each checked in its source
 * (buserror/simavr, tag v1.6):
 *  - avr_spi: a master SPDR write completes after a fixed 100 us whatever the SPI clock. That
 *    would make one 15-byte MPU-6000 burst read take 1.5 ms instead of ~20 us, so the harness
 *    replaces the SPDR write handler with one that completes after 8 SCK periods of the clock
 *    the firmware configured (SPR1:0, SPI2X), raises SPIF and exchanges the byte with the
 *    MPU-6000 model (MISO byte into simavr's SPI_IRQ_INPUT, which also sets SPIF).
 *  - avr_timer drives the OCnx pins in fast PWM (its TIMER_IRQ_OUT_COMP IRQs are connected to
 *    the pins' IRQs), but it does not model the datasheet's override of PORTx by a connected
 *    OCnx: a PORTB write (the MPU chip select) re-raises PB6 with PORTB6 = 0 in the middle of
 *    a pulse. The ESC measurement therefore computes each output pin's level as the
 *    ATmega2560 does (DDR clear: not driven; COMnx != 0: the compare unit's output; else PORT)
 *    from the compare IRQ and the pin IRQ, and times the edges of that level.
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
#include "qlhil.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <avr_extint.h>
#include <avr_ioport.h>
#include <avr_spi.h>
#include <avr_timer.h>
#include <avr_uart.h>
#include <avr_watchdog.h>
#include <sim_avr.h>
#include <sim_core.h>
#include <sim_cycle_timers.h>
#include <sim_elf.h>
#include <sim_io.h>
#include <sim_irq.h>

/* ------------------------------------------------------------- MPU-6000 register map
 * (InvenSense RM-MPU-6000A-00 rev 4.2) */
enum {
    R_SMPLRT_DIV = 0x19, R_CONFIG = 0x1A, R_GYRO_CONFIG = 0x1B, R_ACCEL_CONFIG = 0x1C,
    R_INT_PIN_CFG = 0x37, R_INT_ENABLE = 0x38, R_INT_STATUS = 0x3A, R_DATA0 = 0x3B,
    R_DATA_END = 0x48, R_SIGNAL_PATH_RESET = 0x68, R_USER_CTRL = 0x6A, R_PWR_MGMT_1 = 0x6B,
    R_WHO_AM_I = 0x75,
};
#define PWR_DEVICE_RESET 0x80
#define PWR_SLEEP 0x40
#define INT_LEVEL 0x80     /* INT_PIN_CFG: active low */
#define LATCH_INT_EN 0x20  /* held until cleared (else a 50 us pulse) */
#define INT_RD_CLEAR 0x10  /* cleared by any read (else by reading INT_STATUS) */
#define DATA_RDY 0x01
#define G0 9.80665
#define PI 3.14159265358979323846

#define LOG_CAP 4096
#define RING_CAP 65536

typedef struct {
    uint8_t buf[RING_CAP];
    size_t head, len;
} ring_t;

static int ring_push(ring_t* r, uint8_t b) {
    if (r->len == RING_CAP) return 0;
    r->buf[(r->head + r->len) % RING_CAP] = b;
    r->len++;
    return 1;
}
static int ring_pop(ring_t* r, uint8_t* b) {
    if (!r->len) return 0;
    *b = r->buf[r->head];
    r->head = (r->head + 1) % RING_CAP;
    r->len--;
    return 1;
}

typedef struct {
    avr_irq_t* pin_irq;
    avr_irq_t* oc_irq;
    uint16_t ddr, port, tccra;
    uint8_t bit, ch;
    int oc_level, level, has_rise;
    uint64_t rise;
    double width_us;
    uint64_t count;
} esc_t;

typedef struct {
    uint64_t cycle;
    uint8_t reg, val;
} mpu_write_t;

struct qlhil {
    avr_io_t io; /* first: the reset callback finds the chip from it */
    avr_t* avr;
    qlhil_board_t b;
    avr_spi_t* spi;
    avr_watchdog_t* wdt;
    avr_irq_t *spi_in, *uart_in, *uart_out, *drdy_irq, *cs_irq, *usb_irq;
    /* MPU-6000 */
    uint8_t reg[128];
    double sample[7];
    int in_txn, first, is_read, latch_deferred;
    uint8_t addr;
    double period, next; /* sample clock [cycles], absolute */
    int clock_on;
    int drdy_level;
    uint64_t pulse_end;
    int pulse_on;
    mpu_write_t* writes;
    size_t n_writes, cap_writes;
    /* SPI transfer in flight */
    int spi_busy;
    /* ESC */
    esc_t esc[QLHIL_N_ESC];
    /* UART */
    ring_t rx, tx;
    int feeding;
    /* resets */
    int reset_pending, reset_cause;
    uint64_t reset_cyc[64];
    int reset_kind[64];
    size_t n_resets;
    qlhil_stats_t st;
    char log[LOG_CAP];
    size_t log_len;
};

/* ------------------------------------------------------------- helpers */
static uint16_t pin_addr(const qlhil_board_t* b, char port) {
    int i = port - 'A';
    return (i >= 0 && i < 12) ? b->pin_addr[i] : 0;
}
static int bit_of(const qlhil_t* h, uint16_t addr, uint8_t bit) {
    return (h->avr->data[addr] >> bit) & 1;
}
static int port_valid(const qlhil_board_t* b, char port, int bit) {
    return pin_addr(b, port) != 0 && bit >= 0 && bit < 8;
}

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

/* ------------------------------------------------------------- MPU-6000 */
static int mpu_sleeping(const qlhil_t* h) { return (h->reg[R_PWR_MGMT_1] & PWR_SLEEP) != 0; }

static void mpu_defaults(qlhil_t* h) {
    memset(h->reg, 0, sizeof h->reg); /* datasheet: 0x00 except these two */
    h->reg[R_PWR_MGMT_1] = 0x40;
    h->reg[R_WHO_AM_I] = 0x68;
}

static void drive_drdy(qlhil_t* h, int level) {
    h->drdy_level = level;
    avr_raise_irq(h->drdy_irq, (uint32_t)level);
}

static avr_cycle_count_t mpu_pulse_end(avr_t* avr, avr_cycle_count_t when, void* param);

/* the INT pin from INT_STATUS/INT_ENABLE/INT_PIN_CFG; `event`: a data-ready just happened */
static void mpu_update_int(qlhil_t* h, int event) {
    uint8_t cfg = h->reg[R_INT_PIN_CFG];
    int active;
    if (cfg & LATCH_INT_EN) {
        active = (h->reg[R_INT_STATUS] & h->reg[R_INT_ENABLE] & DATA_RDY) != 0;
    } else {
        if (event && (h->reg[R_INT_ENABLE] & DATA_RDY)) {
            uint64_t len = (uint64_t)h->b.cpu_hz * h->b.mpu_int_pulse_us / 1000000u;
            h->pulse_end = h->avr->cycle + len;
            h->pulse_on = 1;
            avr_cycle_timer_cancel(h->avr, mpu_pulse_end, h);
            avr_cycle_timer_register(h->avr, len ? len : 1, mpu_pulse_end, h);
        }
        active = h->pulse_on;
    }
    int level = (cfg & INT_LEVEL) ? !active : active;
    if (level != h->drdy_level) drive_drdy(h, level);
}

static avr_cycle_count_t mpu_pulse_end(avr_t* avr, avr_cycle_count_t when, void* param) {
    (void)avr;
    (void)when;
    qlhil_t* h = (qlhil_t*)param;
    h->pulse_on = 0;
    mpu_update_int(h, 0);
    return 0;
}

static int16_t sat16(qlhil_t* h, double x) {
    double r = nearbyint(x);
    if (r > 32767.0) {
        h->st.mpu_saturated++;
        return 32767;
    }
    if (r < -32768.0) {
        h->st.mpu_saturated++;
        return -32768;
    }
    return (int16_t)r;
}

/* the current sample into ACCEL_XOUT_H..GYRO_ZOUT_L with the configured full scales */
static void mpu_latch(qlhil_t* h) {
    int afs = (h->reg[R_ACCEL_CONFIG] >> 3) & 3, fs = (h->reg[R_GYRO_CONFIG] >> 3) & 3;
    double a_lsb = 16384.0 / (double)(1 << afs) / G0;         /* LSB per m/s^2 */
    double g_lsb = 131.0 / (double)(1 << fs) * 180.0 / PI;    /* LSB per rad/s */
    int16_t w[7];
    for (int i = 0; i < 3; i++) w[i] = sat16(h, h->sample[i] * a_lsb);
    w[3] = sat16(h, (h->sample[3] - 36.53) * 340.0);
    for (int i = 0; i < 3; i++) w[4 + i] = sat16(h, h->sample[4 + i] * g_lsb);
    for (int i = 0; i < 7; i++) {
        h->reg[R_DATA0 + 2 * i] = (uint8_t)((uint16_t)w[i] >> 8);
        h->reg[R_DATA0 + 2 * i + 1] = (uint8_t)((uint16_t)w[i] & 0xFF);
    }
}

static avr_cycle_count_t mpu_tick(avr_t* avr, avr_cycle_count_t when, void* param);

/* (re)start the sample clock from now with the configured rate (writes to SMPLRT_DIV, CONFIG,
 * or the end of sleep re-phase it) */
static void mpu_restart_clock(qlhil_t* h) {
    uint8_t dlpf = h->reg[R_CONFIG] & 7;
    double gyro_rate = (dlpf == 0 || dlpf == 7) ? 8000.0 : 1000.0;
    h->period = (double)h->b.cpu_hz * (1.0 + h->reg[R_SMPLRT_DIV]) / gyro_rate;
    h->next = (double)h->avr->cycle + h->period;
    avr_cycle_timer_cancel(h->avr, mpu_tick, h);
    h->clock_on = 1;
    avr_cycle_timer_register(h->avr, (avr_cycle_count_t)llround(h->period), mpu_tick, h);
}

static avr_cycle_count_t mpu_tick(avr_t* avr, avr_cycle_count_t when, void* param) {
    (void)avr;
    qlhil_t* h = (qlhil_t*)param;
    if (!mpu_sleeping(h)) {
        if (h->in_txn && h->is_read) h->latch_deferred = 1; /* a burst read sees one sample */
        else mpu_latch(h);
        h->reg[R_INT_STATUS] |= DATA_RDY;
        h->st.mpu_samples++;
        mpu_update_int(h, 1);
    }
    h->next += h->period;
    avr_cycle_count_t nx = (avr_cycle_count_t)llround(h->next);
    return nx > when ? nx : when + 1;
}

static void mpu_clear_status(qlhil_t* h) {
    if (h->reg[R_INT_STATUS]) {
        h->reg[R_INT_STATUS] = 0;
        mpu_update_int(h, 0);
    }
}

static uint8_t mpu_read_reg(qlhil_t* h, uint8_t r) {
    uint8_t v = h->reg[r];
    if (r >= R_DATA0 && r <= R_DATA_END && mpu_sleeping(h)) v = 0; /* no conversions asleep */
    if (r == R_INT_STATUS || (h->reg[R_INT_PIN_CFG] & INT_RD_CLEAR)) mpu_clear_status(h);
    return v;
}

static void mpu_write_reg(qlhil_t* h, uint8_t r, uint8_t v) {
    if (h->n_writes == h->cap_writes) {
        size_t cap = h->cap_writes ? 2 * h->cap_writes : 256;
        if (cap > (1u << 20)) {
            h->st.mpu_writes_lost++;
            goto apply;
        }
        mpu_write_t* w = (mpu_write_t*)realloc(h->writes, cap * sizeof *w);
        if (!w) {
            h->st.mpu_writes_lost++;
            goto apply;
        }
        h->writes = w;
        h->cap_writes = cap;
    }
    h->writes[h->n_writes].cycle = h->avr->cycle;
    h->writes[h->n_writes].reg = r;
    h->writes[h->n_writes].val = v;
    h->n_writes++;
apply:
    if ((r >= 0x3A && r <= 0x60) || r == R_WHO_AM_I) return; /* read-only */
    switch (r) {
    case R_PWR_MGMT_1:
        if (v & PWR_DEVICE_RESET) { /* every register to its reset value; bit self-clears */
            mpu_defaults(h);
            mpu_update_int(h, 0);
            return;
        }
        {
            int was_asleep = mpu_sleeping(h);
            h->reg[r] = v;
            if (was_asleep && !mpu_sleeping(h)) mpu_restart_clock(h);
        }
        return;
    case R_SIGNAL_PATH_RESET: /* gyro/accel/temp paths: data registers to 0; self-clearing */
        memset(h->reg + R_DATA0, 0, R_DATA_END - R_DATA0 + 1);
        return;
    case R_USER_CTRL:
        if (v & 0x01) memset(h->reg + R_DATA0, 0, R_DATA_END - R_DATA0 + 1); /* SIG_COND_RESET */
        h->reg[r] = v & (uint8_t)~0x07;                                      /* reset bits */
        return;
    case R_SMPLRT_DIV:
    case R_CONFIG:
        h->reg[r] = v;
        mpu_restart_clock(h);
        return;
    default:
        h->reg[r] = v;
        if (r == R_INT_PIN_CFG || r == R_INT_ENABLE) mpu_update_int(h, 0);
    }
}

static int mpu_selected(const qlhil_t* h) {
    uint16_t pin = pin_addr(&h->b, h->b.mpu_cs_port);
    /* an undriven CS (DDR input) floats high through the board's pull-up: not selected */
    return bit_of(h, pin + 1, (uint8_t)h->b.mpu_cs_bit) &&
           !bit_of(h, pin + 2, (uint8_t)h->b.mpu_cs_bit);
}

static void mpu_end_txn(qlhil_t* h) {
    h->in_txn = 0;
    if (h->latch_deferred) {
        h->latch_deferred = 0;
        mpu_latch(h);
    }
}

static void cs_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    (void)value;
    qlhil_t* h = (qlhil_t*)param;
    if (h->in_txn && !mpu_selected(h)) mpu_end_txn(h);
}

/* one SPI byte exchanged with the MPU-6000 (mode 0/3, MSB first): returns MISO */
static uint8_t mpu_byte(qlhil_t* h, uint8_t mosi) {
    if (!mpu_selected(h)) {
        if (h->in_txn) mpu_end_txn(h);
        return 0xFF; /* nothing drives MISO */
    }
    h->st.spi_bytes_to_mpu++;
    uint8_t spcr = h->avr->data[h->b.spcr];
    int cpol = (spcr >> 3) & 1, cpha = (spcr >> 2) & 1, dord = (spcr >> 5) & 1;
    if (cpol != cpha || dord) { /* the MPU-6000 samples on the rising edge, MSB first */
        h->st.spi_bad_mode++;
        h->in_txn = 1;
        h->first = 0;
        h->is_read = 1;
        h->addr = 0x7F; /* the transaction is garbage from here on */
        return 0xFF;
    }
    if (!h->in_txn) {
        h->in_txn = 1;
        h->first = 1;
    }
    if (h->first) {
        h->first = 0;
        h->is_read = (mosi & 0x80) != 0;
        h->addr = mosi & 0x7F;
        if (h->is_read && h->addr == R_DATA0) h->st.mpu_reads_burst++;
        return 0x00;
    }
    uint8_t r = h->addr;
    h->addr = (uint8_t)((h->addr + 1) & 0x7F);
    if (h->is_read) return mpu_read_reg(h, r);
    /* datasheet: 1 MHz SPI for writes (20 MHz only for reading sensor/interrupt registers) */
    int spr = spcr & 3, x2 = h->avr->data[h->b.spsr] & 1;
    int div = (4 << (2 * spr)) >> x2;
    if (spr == 3) div = 128 >> x2;
    if (h->b.cpu_hz / (uint32_t)div > 1000000u) h->st.spi_write_too_fast++;
    mpu_write_reg(h, r, mosi);
    return 0x00;
}

/* ------------------------------------------------------------- SPI (replaces simavr's 100 us) */
static int spi_div(const qlhil_t* h) {
    uint8_t spcr = h->avr->data[h->b.spcr];
    int x2 = h->avr->data[h->b.spsr] & 1;
    static const int d[4] = {4, 16, 64, 128};
    return d[spcr & 3] >> x2;
}

static avr_cycle_count_t spi_done(avr_t* avr, avr_cycle_count_t when, void* param) {
    (void)when;
    qlhil_t* h = (qlhil_t*)param;
    avr_spi_t* p = h->spi;
    h->spi_busy = 0;
    if (!avr_regbit_get(avr, p->spe) || !avr_regbit_get(avr, p->mstr)) return 0;
    h->st.spi_bytes++;
    uint8_t miso = mpu_byte(h, avr->data[p->r_spdr]);
    avr_raise_interrupt(avr, &p->spi);
    avr_raise_irq(h->spi_in, miso); /* input register + SPIF */
    return 0;
}

static void spdr_write(struct avr_t* avr, avr_io_addr_t addr, uint8_t v, void* param) {
    qlhil_t* h = (qlhil_t*)param;
    avr_spi_t* p = h->spi;
    avr_regbit_clear(avr, p->spi.raised);
    avr_core_watch_write(avr, addr, v);
    if (avr_regbit_get(avr, p->spe) && avr_regbit_get(avr, p->mstr)) {
        avr_cycle_timer_cancel(avr, spi_done, h); /* a write during a transfer restarts it */
        h->spi_busy = 1;
        avr_cycle_timer_register(avr, (avr_cycle_count_t)(8 * spi_div(h)), spi_done, h);
    }
}

/* ------------------------------------------------------------- ESC outputs */
static void esc_eval(qlhil_t* h, esc_t* e) {
    int lvl;
    if (!bit_of(h, e->ddr, e->bit)) lvl = 0; /* input: nothing drives the ESC's signal line */
    else if ((h->avr->data[e->tccra] >> (6 - 2 * e->ch)) & 3) lvl = e->oc_level; /* OCnx */
    else lvl = bit_of(h, e->port, e->bit);
    if (lvl == e->level) return;
    e->level = lvl;
    if (lvl) {
        e->rise = h->avr->cycle;
        e->has_rise = 1;
    } else if (e->has_rise) {
        e->width_us = (double)(h->avr->cycle - e->rise) * 1e6 / (double)h->b.cpu_hz;
        e->count++;
        e->has_rise = 0;
    }
}

typedef struct {
    qlhil_t* h;
    int k;
} esc_ref_t;

static void esc_hook_pin(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    (void)value;
    esc_ref_t* r = (esc_ref_t*)param;
    esc_eval(r->h, &r->h->esc[r->k]);
}

static void esc_hook_oc(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    esc_ref_t* r = (esc_ref_t*)param;
    r->h->esc[r->k].oc_level = (int)(value & 1);
    esc_eval(r->h, &r->h->esc[r->k]);
}

/* ------------------------------------------------------------- UART */
static uint64_t uart_byte_cycles(const qlhil_t* h, uint32_t* baud) {
    const uint8_t* d = h->avr->data;
    uint32_t ubrr = ((uint32_t)(d[h->b.ubrrh] & 0x0F) << 8) | d[h->b.ubrrl];
    uint32_t mul = (d[h->b.ucsra] & 0x02) ? 8u : 16u; /* U2Xn */
    uint8_t c = d[h->b.ucsrc];
    int data = 5 + ((c >> 1) & 3) + ((d[h->b.ucsrb] & 0x04) ? 4 : 0); /* UCSZn2:0 */
    if (data > 9) data = 9;
    int bits = 1 + data + (((c >> 4) & 3) ? 1 : 0) + ((c & 0x08) ? 2 : 1);
    uint64_t per_bit = (uint64_t)mul * (ubrr + 1);
    if (baud) *baud = (uint32_t)(h->b.cpu_hz / per_bit);
    return per_bit * (uint64_t)bits;
}

/* the firmware's rate against the radio's: more than 3 % off and every byte is garbled */
static int uart_garbled(qlhil_t* h) {
    uint32_t baud;
    uart_byte_cycles(h, &baud);
    h->st.uart_baud_fw = baud;
    double e = fabs((double)baud - (double)h->b.radio_baud) / (double)h->b.radio_baud;
    return e > 0.03;
}

static void uart_tx_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    qlhil_t* h = (qlhil_t*)param;
    h->st.uart_tx_bytes++;
    if (uart_garbled(h)) {
        h->st.uart_garbled++;
        return;
    }
    if (!ring_push(&h->tx, (uint8_t)value)) h->st.uart_tx_overflow++;
}

static avr_cycle_count_t uart_feed(avr_t* avr, avr_cycle_count_t when, void* param) {
    qlhil_t* h = (qlhil_t*)param;
    uint8_t b;
    if (!ring_pop(&h->rx, &b)) {
        h->feeding = 0;
        return 0;
    }
    if (!(avr->data[h->b.ucsrb] & 0x10)) h->st.uart_rx_dropped_disabled++; /* RXENn */
    else if (uart_garbled(h)) h->st.uart_garbled++;
    else {
        avr_raise_irq(h->uart_in, b);
        h->st.uart_rx_delivered++;
    }
    if (!h->rx.len) {
        h->feeding = 0;
        return 0;
    }
    return when + uart_byte_cycles(h, NULL);
}

static void uart_start_feed(qlhil_t* h) {
    if (h->feeding || !h->rx.len) return;
    h->feeding = 1;
    avr_cycle_timer_register(h->avr, uart_byte_cycles(h, NULL), uart_feed, h);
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
    while (avr->cycle < cycle) {
        int s = avr->state;
        if (s != cpu_Running && s != cpu_Sleeping) { /* crashed or done: time passes, no code */
            avr->cycle = cycle;
            break;
        }
        avr_run(avr);
        if (h->reset_pending) post_reset(h);
    }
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
