/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, MSB first, no xorout), as groundstation's crc.py. */
#ifndef QL_CRC16_H
#define QL_CRC16_H

#include <stddef.h>
#include <stdint.h>

#define QL_CRC_INIT 0xFFFFu

uint16_t ql_crc16_update(uint16_t crc, uint8_t b);
uint16_t ql_crc16(const uint8_t* data, size_t n);

#endif
