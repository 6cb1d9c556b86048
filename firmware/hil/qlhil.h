/* qlhil: the APM 2.6 board around simavr's ATmega2560 (host shared library, libqlhil.so).
 *
 * The firmware ELF runs cycle by cycle in libsimavr; this library adds what the board wires
 * to the chip: an MPU-6000 on SPI0 (register file, data-ready timing, full-scale conversion),
 * the ESC outputs (high-pulse widths from the pins' effective level), the radio UART (bytes
 * paced at the configured baud rate), LEDs, the USB mux sense pin, and the reset causes.
 *
 * Independence: every pin and register address comes from qlhil_board_t, filled by
 * firmware_emu/hil/board.py from the ATmega2560 / MPU-6000 datasheets and the APM 2.6
 * schematic (ArduPilot's APM2 HAL). Nothing here includes the firmware's board headers.
 */
#ifndef QLHIL_H
#define QLHIL_H

#include <stddef.h>
#include <stdint.h>

#define QLHIL_API __attribute__((visibility("default")))
#define QLHIL_ABI_VERSION 2
#define QLHIL_N_ESC 4
#define QLHIL_N_LED 3

/* Pins are (port letter 'A'..'L', bit 0..7). Register addresses are data-space addresses. */
typedef struct {
    uint32_t abi_version; /* QLHIL_ABI_VERSION */
    uint32_t cpu_hz;
    char mcu[16]; /* simavr core name: "atmega2560" */
    /* ATmega2560 register map (datasheet, "Register Summary") */
    uint16_t pin_addr[12]; /* PINx of ports A..L (0: no such port); DDRx = +1, PORTx = +2 */
    uint16_t spcr, spsr, spdr, mcusr;
    uint16_t ucsra, ucsrb, ucsrc, ubrrl, ubrrh; /* the radio UART's registers */
    char uart_name;                             /* simavr's name of that UART: '0' */
    char spi_name;                              /* '0' */
    uint8_t mcusr_wdrf_bit, mcusr_porf_bit;
    /* APM 2.6 board */
    char mpu_cs_port, mpu_cs_bit;
    char mpu_drdy_port, mpu_drdy_bit;
    char esc_port[QLHIL_N_ESC], esc_bit[QLHIL_N_ESC];
    char esc_timer[QLHIL_N_ESC];      /* the OCnx that drives the pin: timer '1', '4' */
    uint8_t esc_channel[QLHIL_N_ESC]; /* 0 = A, 1 = B, 2 = C */
    uint16_t esc_tccra[QLHIL_N_ESC];  /* TCCRnA of that timer (its COMnx bits) */
    char led_port[QLHIL_N_LED], led_bit[QLHIL_N_LED];
    uint8_t led_active_low;
    char usb_mux_port, usb_mux_bit;
    uint8_t usb_mux_level; /* what the sense pin reads: 0 = no USB, telemetry connected */
    uint32_t radio_baud;   /* the XBee's configured rate [bit/s] */
    uint32_t mpu_int_pulse_us; /* INT pulse width when not latched (datasheet: 50 us) */
} qlhil_board_t;

typedef struct {
    uint64_t spi_bytes, spi_bytes_to_mpu, spi_bad_mode, spi_write_too_fast;
    uint64_t mpu_samples, mpu_reads_burst, mpu_saturated;
    uint64_t uart_rx_delivered, uart_rx_dropped_disabled, uart_tx_bytes, uart_garbled;
    uint64_t uart_tx_overflow, uart_rx_overflow;
    uint32_t uart_baud_fw; /* the baud rate the firmware configured (0 before) */
    uint32_t mpu_writes_lost;
    uint32_t wdrf_set_by_harness, porf_set_by_harness;
    uint32_t resets;
    /* the loop's wake-up: cycles from the data-ready rise to the firmware's burst read of the
     * sample (its first SPI byte), over every sample read */
    uint32_t drdy_reads, drdy_latency_max_cyc;
    uint64_t drdy_latency_sum_cyc;
} qlhil_stats_t;

enum { QLHIL_RUNNING = 0, QLHIL_SLEEPING = 1, QLHIL_CRASHED = 2, QLHIL_DONE = 3 };
enum { QLHIL_RESET_WATCHDOG = 1, QLHIL_RESET_OTHER = 2 };

typedef struct qlhil qlhil_t;

#ifdef __cplusplus
extern "C" {
#endif
QLHIL_API int qlhil_abi_version(void);
/* NULL on failure, with a message in err */
QLHIL_API qlhil_t* qlhil_new(const char* elf, const qlhil_board_t* board, char* err, size_t errlen);
QLHIL_API void qlhil_free(qlhil_t* h);
QLHIL_API uint64_t qlhil_cycles(const qlhil_t* h);
QLHIL_API int qlhil_state(const qlhil_t* h);
QLHIL_API void qlhil_run_until(qlhil_t* h, uint64_t cycle);
/* ax ay az [m/s^2], temp [degC], gx gy gz [rad/s], sensor frame; latched at the next sample */
QLHIL_API void qlhil_set_sample_si(qlhil_t* h, const double si[7]);
QLHIL_API size_t qlhil_uart_write(qlhil_t* h, const uint8_t* data, size_t n);
QLHIL_API size_t qlhil_uart_read(qlhil_t* h, uint8_t* buf, size_t cap);
QLHIL_API size_t qlhil_uart_pending(const qlhil_t* h); /* transmitted bytes not yet read */
QLHIL_API void qlhil_pulses(const qlhil_t* h, double width_us[4], uint64_t counts[4]);
QLHIL_API uint32_t qlhil_leds(const qlhil_t* h);
/* writes[start..] into the arrays (up to cap); returns the total number recorded */
QLHIL_API size_t qlhil_mpu_writes(const qlhil_t* h, size_t start, uint64_t* cyc, uint8_t* reg,
                                  uint8_t* val, size_t cap);
QLHIL_API size_t qlhil_resets(const qlhil_t* h, uint64_t* cyc, int* cause, size_t cap);
QLHIL_API uint8_t qlhil_mpu_reg(const qlhil_t* h, uint8_t reg);
/* The chip's EEPROM, as a programmer leaves it (avrdude -U eeprom:w): n bytes at addr. The
 * firmware reads it when its code does (the key record at boot), so write before the first
 * run. 0 if written; -1 if [addr, addr + n) is not inside the MCU's EEPROM (nothing written). */
QLHIL_API int qlhil_eeprom_write(qlhil_t* h, uint32_t addr, const uint8_t* data, size_t n);
/* n bytes of the EEPROM at addr into buf: 0, or -1 if out of range (nothing read). */
QLHIL_API int qlhil_eeprom_read(const qlhil_t* h, uint32_t addr, uint8_t* buf, size_t n);
QLHIL_API void qlhil_stats(const qlhil_t* h, qlhil_stats_t* out);
QLHIL_API size_t qlhil_log(const qlhil_t* h, char* buf, size_t cap);
/* one call per lockstep step: set the sample (NULL: keep), run to `cycle`, read the UART
 * (returns the number of bytes; more may remain: qlhil_uart_pending) and the pulses */
QLHIL_API size_t qlhil_step(qlhil_t* h, uint64_t cycle, const double* si, uint8_t* buf, size_t cap,
                            double width_us[4]);
#ifdef __cplusplus
}
#endif

#endif
