/* hil_internal.h: what the board models of libqlhil.so share (private; the API is qlhil.h).
 *
 * qlhil.c    ELF load, the chip lifecycle (resets), the exported API
 * mpu6000.c  the MPU-6000 on SPI0: register file, sample clock, data-ready pin
 * spi.c      the SPI master timing (replaces simavr's SPDR write handler)
 * esc.c      the ESC outputs: high-pulse widths from the pins' effective level
 * uart.c     the radio UART: byte pacing at the configured baud rate, the byte buffers
 */
#ifndef QLHIL_HIL_INTERNAL_H
#define QLHIL_HIL_INTERNAL_H

#include "qlhil.h"

#include <stddef.h>
#include <stdint.h>

#include <avr_spi.h>
#include <avr_watchdog.h>
#include <sim_avr.h>
#include <sim_io.h>
#include <sim_irq.h>

#define LOG_CAP 4096
#define RING_CAP 65536

typedef struct {
    uint8_t buf[RING_CAP];
    size_t head, len;
} ring_t;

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
    uint64_t drdy_rise_cyc; /* the last data-ready rise, for the read latency */
    int drdy_unread;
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
static inline uint16_t pin_addr(const qlhil_board_t* b, char port) {
    int i = port - 'A';
    return (i >= 0 && i < 12) ? b->pin_addr[i] : 0;
}
static inline int bit_of(const qlhil_t* h, uint16_t addr, uint8_t bit) {
    return (h->avr->data[addr] >> bit) & 1;
}
static inline int port_valid(const qlhil_board_t* b, char port, int bit) {
    return pin_addr(b, port) != 0 && bit >= 0 && bit < 8;
}

/* ------------------------------------------------------------- mpu6000.c */
void mpu_defaults(qlhil_t* h);
void drive_drdy(qlhil_t* h, int level);
/* the INT pin from INT_STATUS/INT_ENABLE/INT_PIN_CFG; `event`: a data-ready just happened */
void mpu_update_int(qlhil_t* h, int event);
avr_cycle_count_t mpu_tick(avr_t* avr, avr_cycle_count_t when, void* param);
void mpu_end_txn(qlhil_t* h);
void cs_hook(struct avr_irq_t* irq, uint32_t value, void* param);
/* one SPI byte exchanged with the MPU-6000 (mode 0/3, MSB first): returns MISO */
uint8_t mpu_byte(qlhil_t* h, uint8_t mosi);

/* ------------------------------------------------------------- spi.c */
void spdr_write(struct avr_t* avr, avr_io_addr_t addr, uint8_t v, void* param);

/* ------------------------------------------------------------- esc.c */
typedef struct {
    qlhil_t* h;
    int k;
} esc_ref_t;

void esc_eval(qlhil_t* h, esc_t* e);
void esc_hook_pin(struct avr_irq_t* irq, uint32_t value, void* param);
void esc_hook_oc(struct avr_irq_t* irq, uint32_t value, void* param);

/* ------------------------------------------------------------- uart.c */
int ring_push(ring_t* r, uint8_t b);
int ring_pop(ring_t* r, uint8_t* b);
void uart_tx_hook(struct avr_irq_t* irq, uint32_t value, void* param);
void uart_start_feed(qlhil_t* h);

#endif
