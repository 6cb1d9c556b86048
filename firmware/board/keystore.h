/* The radio key record in the ATmega2560's EEPROM (core/auth.h QL_AUTH_RECORD_*; PROTOCOL.md
 * "Authenticated frames"). Written at flash time from the ground's key file
 * (`groundstation keys provision VEH --eep F` / `make eeprom`, then avrdude -U eeprom:w:F:i),
 * read once at boot. An erased EEPROM (0xFF) is no record: the vehicle stays unauthenticated.
 * The key never leaves the MCU: it is copied into the decoder's context and the copy on the
 * stack is cleared. */
#ifndef QL_KEYSTORE_H
#define QL_KEYSTORE_H

#include <stdint.h>
#include "../core/auth.h"

/* The QL_AUTH_RECORD_LEN bytes at QL_AUTH_RECORD_ADDR. */
void keystore_read(uint8_t rec[QL_AUTH_RECORD_LEN]);

#endif
