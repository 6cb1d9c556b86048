/* spi.c: the SPI master timing (replaces simavr's 100 us). See qlhil.h, hil_internal.h.
 *
 * simavr 1.6 (Debian libsimavr-dev, checked in buserror/simavr tag v1.6):
 *  - avr_spi: a master SPDR write completes after a fixed 100 us whatever the SPI clock. That
 *    would make one 15-byte MPU-6000 burst read take 1.5 ms instead of ~20 us, so the harness
 *    replaces the SPDR write handler with one that completes after 8 SCK periods of the clock
 *    the firmware configured (SPR1:0, SPI2X), raises SPIF and exchanges the byte with the
 *    MPU-6000 model (MISO byte into simavr's SPI_IRQ_INPUT, which also sets SPIF).
 */
#include "hil_internal.h"

#include <sim_core.h>
#include <sim_cycle_timers.h>

static int spi_div(const qlhil_t* h) {
    uint8_t spcr = h->avr->data[h->b.spcr];
    int x2 = h->avr->data[h->b.spsr] & 1;
    static const int d[4] = {4, 16, 64, 128};
    return d[spcr & 3] >> x2;
}

static avr_cycle_count_t spi_done(avr_t* avr, avr_cycle_count_t when, void* param) {
    (void)when;
    qlhil_t* h = (qlhil_t*)param;
    avr_spi_t* p = h->spi;
    h->spi_busy = 0;
    if (!avr_regbit_get(avr, p->spe) || !avr_regbit_get(avr, p->mstr)) return 0;
    h->st.spi_bytes++;
    uint8_t miso = mpu_byte(h, avr->data[p->r_spdr]);
    avr_raise_interrupt(avr, &p->spi);
    avr_raise_irq(h->spi_in, miso); /* input register + SPIF */
    return 0;
}

void spdr_write(struct avr_t* avr, avr_io_addr_t addr, uint8_t v, void* param) {
    qlhil_t* h = (qlhil_t*)param;
    avr_spi_t* p = h->spi;
    avr_regbit_clear(avr, p->spi.raised);
    avr_core_watch_write(avr, addr, v);
    if (avr_regbit_get(avr, p->spe) && avr_regbit_get(avr, p->mstr)) {
        avr_cycle_timer_cancel(avr, spi_done, h); /* a write during a transfer restarts it */
        h->spi_busy = 1;
        avr_cycle_timer_register(avr, (avr_cycle_count_t)(8 * spi_div(h)), spi_done, h);
    }
}
