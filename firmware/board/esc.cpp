#include "esc.h"

#include <util/atomic.h>

void esc_init(float off_us) {
    TCCR1A = ESC_T1_TCCRA;
    TCCR1B = ESC_T1_TCCRB;
    ICR1 = ESC_TOP;
    TCCR4A = ESC_T4_TCCRA;
    TCCR4B = ESC_T4_TCCRB;
    ICR4 = ESC_TOP;
    float off[4] = {off_us, off_us, off_us, off_us};
    esc_write(off, 4);
    ESC_T1_DDR |= ESC_T1_BITS;
    ESC_T4_DDR |= ESC_T4_BITS;
}

void esc_write(const float* p, uint8_t n) {
    uint16_t t[4] = {0, 0, 0, 0};
    for (uint8_t k = 0; k < n && k < 4; k++) t[k] = esc_ticks_from_us(p[k]);
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { /* 16-bit registers share one TEMP byte */
        ESC_OUT1_OCR = t[0];
        ESC_OUT2_OCR = t[1];
        ESC_OUT3_OCR = t[2];
        ESC_OUT4_OCR = t[3];
    }
}
