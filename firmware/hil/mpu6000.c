/* mpu6000.c: the MPU-6000 on SPI0 (the SPI slave side, register file, sample clock with
 * full-scale conversion, data-ready INT pin). See qlhil.h, hil_internal.h.
 */
#include "hil_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <sim_cycle_timers.h>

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

/* ------------------------------------------------------------- MPU-6000 */
static int mpu_sleeping(const qlhil_t* h) { return (h->reg[R_PWR_MGMT_1] & PWR_SLEEP) != 0; }

void mpu_defaults(qlhil_t* h) {
    memset(h->reg, 0, sizeof h->reg); /* datasheet: 0x00 except these two */
    h->reg[R_PWR_MGMT_1] = 0x40;
    h->reg[R_WHO_AM_I] = 0x68;
}

void drive_drdy(qlhil_t* h, int level) {
    h->drdy_level = level;
    avr_raise_irq(h->drdy_irq, (uint32_t)level);
}

static avr_cycle_count_t mpu_pulse_end(avr_t* avr, avr_cycle_count_t when, void* param);

/* the INT pin from INT_STATUS/INT_ENABLE/INT_PIN_CFG; `event`: a data-ready just happened */
void mpu_update_int(qlhil_t* h, int event) {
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

avr_cycle_count_t mpu_tick(avr_t* avr, avr_cycle_count_t when, void* param);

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

avr_cycle_count_t mpu_tick(avr_t* avr, avr_cycle_count_t when, void* param) {
    (void)avr;
    qlhil_t* h = (qlhil_t*)param;
    if (!mpu_sleeping(h)) {
        if (h->in_txn && h->is_read) h->latch_deferred = 1; /* a burst read sees one sample */
        else mpu_latch(h);
        h->reg[R_INT_STATUS] |= DATA_RDY;
        h->st.mpu_samples++;
        h->drdy_rise_cyc = when;
        h->drdy_unread = 1;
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

void mpu_end_txn(qlhil_t* h) {
    h->in_txn = 0;
    if (h->latch_deferred) {
        h->latch_deferred = 0;
        mpu_latch(h);
    }
}

void cs_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    (void)value;
    qlhil_t* h = (qlhil_t*)param;
    if (h->in_txn && !mpu_selected(h)) mpu_end_txn(h);
}

/* one SPI byte exchanged with the MPU-6000 (mode 0/3, MSB first): returns MISO */
uint8_t mpu_byte(qlhil_t* h, uint8_t mosi) {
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
        if (h->is_read && h->addr == R_DATA0) {
            h->st.mpu_reads_burst++;
            if (h->drdy_unread) {
                uint64_t lat = h->avr->cycle - h->drdy_rise_cyc;
                h->drdy_unread = 0;
                h->st.drdy_reads++;
                h->st.drdy_latency_sum_cyc += lat;
                if (lat > h->st.drdy_latency_max_cyc) h->st.drdy_latency_max_cyc = (uint32_t)lat;
            }
        }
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
