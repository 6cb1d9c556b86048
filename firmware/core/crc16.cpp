#include "crc16.h"

#if defined(__AVR__)
#include <util/crc16.h> /* avr-libc: _crc_xmodem_update is the same CRC, MSB first, in asm */
uint16_t ql_crc16_update(uint16_t crc, uint8_t b) { return _crc_xmodem_update(crc, b); }
#else
uint16_t ql_crc16_update(uint16_t crc, uint8_t b) {
    crc ^= (uint16_t)b << 8;
    for (uint8_t i = 0; i < 8; i++) crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    return crc;
}
#endif

uint16_t ql_crc16(const uint8_t* data, size_t n) {
    uint16_t crc = QL_CRC_INIT;
    for (size_t i = 0; i < n; i++) crc = ql_crc16_update(crc, data[i]);
    return crc;
}
