#include "keystore.h"

#include <avr/eeprom.h>

void keystore_read(uint8_t rec[QL_AUTH_RECORD_LEN]) {
    eeprom_read_block(rec, (const void*)QL_AUTH_RECORD_ADDR, QL_AUTH_RECORD_LEN);
}
