/* uart.c: the radio UART (bytes paced at the configured baud rate, the rx/tx buffers). See
 * qlhil.h, hil_internal.h.
 */
#include "hil_internal.h"

#include <math.h>

#include <sim_cycle_timers.h>

int ring_push(ring_t* r, uint8_t b) {
    if (r->len == RING_CAP) return 0;
    r->buf[(r->head + r->len) % RING_CAP] = b;
    r->len++;
    return 1;
}
int ring_pop(ring_t* r, uint8_t* b) {
    if (!r->len) return 0;
    *b = r->buf[r->head];
    r->head = (r->head + 1) % RING_CAP;
    r->len--;
    return 1;
}

/* ------------------------------------------------------------- UART */
static uint64_t uart_byte_cycles(const qlhil_t* h, uint32_t* baud) {
    const uint8_t* d = h->avr->data;
    uint32_t ubrr = ((uint32_t)(d[h->b.ubrrh] & 0x0F) << 8) | d[h->b.ubrrl];
    uint32_t mul = (d[h->b.ucsra] & 0x02) ? 8u : 16u; /* U2Xn */
    uint8_t c = d[h->b.ucsrc];
    int data = 5 + ((c >> 1) & 3) + ((d[h->b.ucsrb] & 0x04) ? 4 : 0); /* UCSZn2:0 */
    if (data > 9) data = 9;
    int bits = 1 + data + (((c >> 4) & 3) ? 1 : 0) + ((c & 0x08) ? 2 : 1);
    uint64_t per_bit = (uint64_t)mul * (ubrr + 1);
    if (baud) *baud = (uint32_t)(h->b.cpu_hz / per_bit);
    return per_bit * (uint64_t)bits;
}

/* the firmware's rate against the radio's: more than 3 % off and every byte is garbled */
static int uart_garbled(qlhil_t* h) {
    uint32_t baud;
    uart_byte_cycles(h, &baud);
    h->st.uart_baud_fw = baud;
    double e = fabs((double)baud - (double)h->b.radio_baud) / (double)h->b.radio_baud;
    return e > 0.03;
}

void uart_tx_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    qlhil_t* h = (qlhil_t*)param;
    h->st.uart_tx_bytes++;
    if (uart_garbled(h)) {
        h->st.uart_garbled++;
        return;
    }
    if (!ring_push(&h->tx, (uint8_t)value)) h->st.uart_tx_overflow++;
}

static avr_cycle_count_t uart_feed(avr_t* avr, avr_cycle_count_t when, void* param) {
    qlhil_t* h = (qlhil_t*)param;
    uint8_t b;
    if (!ring_pop(&h->rx, &b)) {
        h->feeding = 0;
        return 0;
    }
    if (!(avr->data[h->b.ucsrb] & 0x10)) h->st.uart_rx_dropped_disabled++; /* RXENn */
    else if (uart_garbled(h)) h->st.uart_garbled++;
    else {
        avr_raise_irq(h->uart_in, b);
        h->st.uart_rx_delivered++;
    }
    if (!h->rx.len) {
        h->feeding = 0;
        return 0;
    }
    return when + uart_byte_cycles(h, NULL);
}

void uart_start_feed(qlhil_t* h) {
    if (h->feeding || !h->rx.len) return;
    h->feeding = 1;
    avr_cycle_timer_register(h->avr, uart_byte_cycles(h, NULL), uart_feed, h);
}
