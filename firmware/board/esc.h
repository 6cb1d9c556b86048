/* ESC outputs: 490 Hz PWM on OUT1..OUT4 (Timer1, Timer4), 0.5 us resolution. */
#ifndef QL_ESC_H
#define QL_ESC_H

#include <stdint.h>
#include "apm26_pins.h"
#include "../core/qlmath.h"

/* Pulse [us] -> compare value [ticks], clamped to the frame. */
static inline uint16_t esc_ticks_from_us(float us) {
    if (!ql_gt(us, 0.0f)) return 0;
    float t = us * (float)ESC_TICKS_PER_US + 0.5f;
    return ql_ge(t, (float)ESC_TOP) ? (uint16_t)ESC_TOP : (uint16_t)t;
}

void esc_init(float off_us);
void esc_write(const float* pulses_us, uint8_t n);

#endif
