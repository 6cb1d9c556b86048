/* APM 2.6 (ATmega2560 @ 16 MHz): every pin and timer the firmware uses, in this one file.
 *
 * Layout as documented by ArduPilot's APM2 HAL (AP_HAL_AVR: SPIDriver_APM2, RCOutput_APM2,
 * AP_InertialSensor_MPU6000) and the ArduCopter APM2 config:
 *   SPI0 (PB1 SCK, PB2 MOSI, PB3 MISO): MPU-6000 (CS PB0 = D53, DRDY on PE6 = INT6) and the
 *   MS5611 barometer (CS PG1 = D40, held high: unused, but it must not drive MISO). The
 *   dataflash (USART3 in SPI mode, CS PA6 = D28) is held deselected too.
 *   Outputs OUT1..OUT8: OUT1 PB6/OC1B, OUT2 PB5/OC1A (Timer1); OUT3 PH5/OC4C, OUT4 PH4/OC4B,
 *   OUT5 PH3/OC4A (Timer4); OUT6 PE5/OC3C, OUT7 PE4/OC3B, OUT8 PE3/OC3A (Timer3).
 *   LEDs (active low): A red PA5 = D27, B yellow PA4 = D26, C blue PA3 = D25.
 *   Telemetry port: UART0 (shared with USB through a multiplexer; USB_MUX sense PA1 = D23:
 *   high while USB is connected, and then the telemetry port is cut off).
 * Timer0 stays the Arduino core's (millis/micros). Timer5 (PPM input on the APM) is unused.
 */
#ifndef QL_APM26_PINS_H
#define QL_APM26_PINS_H

#include <avr/io.h>

/* ---- SPI0 and its chip selects */
#define PIN_SPI_SCK_DDR DDRB
#define PIN_SPI_SCK_BIT PB1
#define PIN_SPI_MOSI_BIT PB2
#define PIN_SPI_MISO_BIT PB3
#define MPU_CS_PORT PORTB
#define MPU_CS_DDR DDRB
#define MPU_CS_BIT PB0 /* D53; also the SPI SS pin, an output so the SPI stays master */
#define MPU_DRDY_PIN PINE
#define MPU_DRDY_DDR DDRE
#define MPU_DRDY_BIT PE6 /* INT6; polled, latched high until a register read */
/* its external interrupt, rising edge: only to wake the loop's idle sleep (board.cpp) */
#define MPU_DRDY_EICR EICRB
#define MPU_DRDY_ISC_RISING (_BV(ISC61) | _BV(ISC60))
#define MPU_DRDY_INT INT6
#define MPU_DRDY_INTF INTF6
#define MPU_DRDY_vect INT6_vect
#define BARO_CS_PORT PORTG
#define BARO_CS_DDR DDRG
#define BARO_CS_BIT PG1 /* D40 */
#define FLASH_CS_PORT PORTA
#define FLASH_CS_DDR DDRA
#define FLASH_CS_BIT PA6 /* D28 */
/* SPI clocks: 500 kHz for register writes at init, 8 MHz for sensor reads (MPU-6000 limits
 * 1 MHz / 20 MHz). SPI mode 3. */
#define SPI_SPCR_MODE (_BV(SPE) | _BV(MSTR) | _BV(CPOL) | _BV(CPHA))
#define SPI_SPCR_500KHZ (SPI_SPCR_MODE | _BV(SPR1))
#define SPI_SPCR_8MHZ (SPI_SPCR_MODE)
#define SPI_SPSR_2X _BV(SPI2X)

/* ---- ESC outputs: motor k (rotor k of firmware_emu's plus_rotors) on OUTk.
 * OUT1 front (+x), OUT2 left (+y), OUT3 rear (-x), OUT4 right (-y); rotors 1 and 3 turn
 * counter-clockwise seen from above, 2 and 4 clockwise (spin -1 / +1 in vehicles.py). */
#define ESC_RATE_HZ 490      /* SimonK accepts up to ~500 Hz frames; ArduCopter's APM default */
#define ESC_TICKS_PER_US 2   /* prescaler 8: 0.5 us per tick */
#define ESC_TOP (16000000UL / 8UL / ESC_RATE_HZ - 1UL) /* ICR: 4080 -> 489.9 Hz */
#define ESC_OUT1_OCR OCR1B   /* PB6 */
#define ESC_OUT2_OCR OCR1A   /* PB5 */
#define ESC_OUT3_OCR OCR4C   /* PH5 */
#define ESC_OUT4_OCR OCR4B   /* PH4 */
#define ESC_T1_DDR DDRB
#define ESC_T1_BITS (_BV(PB6) | _BV(PB5))
#define ESC_T4_DDR DDRH
#define ESC_T4_BITS (_BV(PH5) | _BV(PH4))
/* fast PWM, TOP = ICRn (WGM 14), non-inverting on the used channels, clk/8 */
#define ESC_T1_TCCRA (_BV(COM1A1) | _BV(COM1B1) | _BV(WGM11))
#define ESC_T4_TCCRA (_BV(COM4B1) | _BV(COM4C1) | _BV(WGM41))
#define ESC_T1_TCCRB (_BV(WGM13) | _BV(WGM12) | _BV(CS11))
#define ESC_T4_TCCRB (_BV(WGM43) | _BV(WGM42) | _BV(CS41))

/* ---- LEDs, active low */
#define LED_PORT PORTA
#define LED_DDR DDRA
#define LED_A_BIT PA5 /* red: calibrating (on until calibration completes, thesis 4.2.3) */
#define LED_B_BIT PA4 /* yellow: armed */
#define LED_C_BIT PA3 /* blue: link (a valid setpoint in the last 0.5 s) */
#define USB_MUX_PIN PINA
#define USB_MUX_BIT PA1

/* ---- XBee on the telemetry port: UART0 at 19200 8N1 (thesis: 19200 baud) */
#define XBEE_SERIAL Serial
#define XBEE_BAUD 19200UL

/* ---- 200 Hz loop: the MPU-6000 samples at 1 kHz / (1 + SMPLRT_DIV) and raises DRDY */
#define LOOP_HZ 200
#define MPU_SMPLRT_DIV 4
#define LOOP_TIMEOUT_US 7500UL /* no DRDY for 1.5 periods: run the loop anyway, count it */

#endif
