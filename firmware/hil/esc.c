/* esc.c: the ESC outputs (high-pulse widths from the pins' effective level). See qlhil.h,
 * hil_internal.h.
 *
 * simavr 1.6 (Debian libsimavr-dev, checked in buserror/simavr tag v1.6):
 *  - avr_timer drives the OCnx pins in fast PWM (its TIMER_IRQ_OUT_COMP IRQs are connected to
 *    the pins' IRQs), but it does not model the datasheet's override of PORTx by a connected
 *    OCnx: a PORTB write (the MPU chip select) re-raises PB6 with PORTB6 = 0 in the middle of
 *    a pulse. The ESC measurement therefore computes each output pin's level as the
 *    ATmega2560 does (DDR clear: not driven; COMnx != 0: the compare unit's output; else PORT)
 *    from the compare IRQ and the pin IRQ, and times the edges of that level.
 */
#include "hil_internal.h"

/* ------------------------------------------------------------- ESC outputs */
void esc_eval(qlhil_t* h, esc_t* e) {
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

void esc_hook_pin(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    (void)value;
    esc_ref_t* r = (esc_ref_t*)param;
    esc_eval(r->h, &r->h->esc[r->k]);
}

void esc_hook_oc(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    esc_ref_t* r = (esc_ref_t*)param;
    r->h->esc[r->k].oc_level = (int)(value & 1);
    esc_eval(r->h, &r->h->esc[r->k]);
}
