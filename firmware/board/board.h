/* The thin HAL: LEDs, XBee UART, 200 Hz scheduler (plus mpu6000.h and esc.h). */
#ifndef QL_BOARD_H
#define QL_BOARD_H

#include <stddef.h>
#include <stdint.h>

void board_init(void);
void leds_set(bool a_calibrating, bool b_armed, bool c_link);
/* Non-blocking: true once per loop period (MPU DRDY, or the timeout); *t_us = micros(),
 * *drdy: the MPU has a new sample (false on the timeout). */
bool sched_poll(uint32_t* t_us, bool* drdy);
uint32_t sched_missed(void);     /* loops run on the timeout, without DRDY */
size_t uart_read(uint8_t* buf, size_t cap);
size_t uart_write(const uint8_t* buf, size_t n); /* never blocks: drops what does not fit */
uint32_t uart_dropped(void);

#endif
