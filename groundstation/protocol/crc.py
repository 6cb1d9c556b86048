"""CRC-16/CCITT-FALSE used by the v2 framing (poly 0x1021, init 0xFFFF, no reflection, no xorout).

`binascii.crc_hqx` is the stdlib's bitwise-MSB-first CRC-16 with polynomial 0x1021; with
init 0xFFFF it is CRC-16/CCITT-FALSE (check value 0x29B1 over b"123456789"). avr-libc's
`_crc_xmodem_update` computes the same polynomial MSB-first, so the C firmware can reuse it
starting from 0xFFFF.
"""

from __future__ import annotations

import binascii

CRC_POLY = 0x1021
CRC_INIT = 0xFFFF
CRC_CHECK = 0x29B1  # crc16(b"123456789"), the catalogue check value of CRC-16/CCITT-FALSE


def crc16(data: bytes | bytearray | memoryview) -> int:
    """CRC-16/CCITT-FALSE of ``data``."""
    return binascii.crc_hqx(data, CRC_INIT)
