#include "mpu6000.h"

#include <avr/interrupt.h>
#include <util/delay.h>
#include "apm26_pins.h"

/* the data-ready edge only wakes the loop from its idle sleep; sched_poll reads the pin */
EMPTY_INTERRUPT(MPU_DRDY_vect);

enum {
    REG_SMPLRT_DIV = 0x19, REG_CONFIG = 0x1A, REG_GYRO_CONFIG = 0x1B, REG_ACCEL_CONFIG = 0x1C,
    REG_INT_PIN_CFG = 0x37, REG_INT_ENABLE = 0x38, REG_ACCEL_XOUT_H = 0x3B,
    REG_SIGNAL_PATH_RESET = 0x68, REG_USER_CTRL = 0x6A, REG_PWR_MGMT_1 = 0x6B, REG_WHO_AM_I = 0x75,
};

static inline void cs_low(void) { MPU_CS_PORT &= (uint8_t)~_BV(MPU_CS_BIT); }
static inline void cs_high(void) { MPU_CS_PORT |= _BV(MPU_CS_BIT); }

static uint8_t xfer(uint8_t b) {
    SPDR = b;
    while (!(SPSR & _BV(SPIF))) {
    }
    return SPDR;
}

static void write_reg(uint8_t reg, uint8_t v) {
    cs_low();
    xfer(reg);
    xfer(v);
    cs_high();
    _delay_us(10);
}

static uint8_t read_reg(uint8_t reg) {
    cs_low();
    xfer(reg | 0x80);
    uint8_t v = xfer(0);
    cs_high();
    return v;
}

bool mpu_init(void) {
    /* deselect every device on the bus before the SPI is enabled */
    BARO_CS_DDR |= _BV(BARO_CS_BIT);
    BARO_CS_PORT |= _BV(BARO_CS_BIT);
    FLASH_CS_DDR |= _BV(FLASH_CS_BIT);
    FLASH_CS_PORT |= _BV(FLASH_CS_BIT);
    MPU_CS_DDR |= _BV(MPU_CS_BIT);
    cs_high();
    MPU_DRDY_DDR &= (uint8_t)~_BV(MPU_DRDY_BIT);
    PIN_SPI_SCK_DDR |= _BV(PIN_SPI_SCK_BIT) | _BV(PIN_SPI_MOSI_BIT);
    SPCR = SPI_SPCR_500KHZ;
    SPSR = SPI_SPSR_2X;
    write_reg(REG_PWR_MGMT_1, 0x80); /* device reset */
    _delay_ms(100);
    write_reg(REG_SIGNAL_PATH_RESET, 0x07);
    _delay_ms(100);
    write_reg(REG_PWR_MGMT_1, 0x03);  /* clock: PLL on the z gyro */
    write_reg(REG_USER_CTRL, 0x10);   /* I2C interface off: SPI only */
    _delay_ms(1);
    if (read_reg(REG_WHO_AM_I) != 0x68) return false;
    write_reg(REG_SMPLRT_DIV, MPU_SMPLRT_DIV); /* 1 kHz / 5 = 200 Hz */
    write_reg(REG_CONFIG, 0x03);               /* DLPF 42 Hz (gyro), 44 Hz (accel) */
    write_reg(REG_GYRO_CONFIG, 0x18);          /* +-2000 deg/s: 16.4 LSB/(deg/s) */
    write_reg(REG_ACCEL_CONFIG, 0x10);         /* +-8 g: 4096 LSB/g */
    write_reg(REG_INT_PIN_CFG, 0x30);          /* DRDY latched high, cleared by any read */
    write_reg(REG_INT_ENABLE, 0x01);           /* data-ready interrupt */
    SPCR = SPI_SPCR_8MHZ;
    SPSR = SPI_SPSR_2X;
    MPU_DRDY_EICR |= MPU_DRDY_ISC_RISING; /* INT6 on the rising edge, wakes the idle sleep */
    EIFR = _BV(MPU_DRDY_INTF);
    EIMSK |= _BV(MPU_DRDY_INT);
    return true;
}

bool mpu_data_ready(void) { return (MPU_DRDY_PIN & _BV(MPU_DRDY_BIT)) != 0; }

void mpu_read(int16_t raw[7]) {
    cs_low();
    xfer(REG_ACCEL_XOUT_H | 0x80);
    for (uint8_t i = 0; i < 7; i++) {
        uint8_t hi = xfer(0);
        uint8_t lo = xfer(0);
        raw[i] = (int16_t)(((uint16_t)hi << 8) | lo); /* big-endian on the sensor */
    }
    cs_high();
}
