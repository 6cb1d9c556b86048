/* MPU-6000 over SPI0: raw accelerometer, temperature and gyro words (sensor frame). */
#ifndef QL_MPU6000_H
#define QL_MPU6000_H

#include <stdint.h>

bool mpu_init(void);              /* false if WHO_AM_I is wrong (no sensor / bus fault) */
bool mpu_data_ready(void);        /* DRDY latched */
void mpu_read(int16_t raw[7]);    /* ax ay az temp gx gy gz, clears DRDY */

#endif
