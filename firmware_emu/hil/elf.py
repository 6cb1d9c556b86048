"""Is this ELF something the emulated board can run? Checked before simavr loads it.

Refused with `FirmwareImageError` and what was checked: a missing file, not an ELF, not an AVR
ELF (e_machine 83), or one built for another MCU (simavr's ``.mmcu`` section, avr-gcc's device
note, else the architecture in e_flags and whether the image fits the board's flash).
"""

from __future__ import annotations

import struct
from pathlib import Path

from firmware_emu.hil.board import APM26, BoardMap
from firmware_emu.hil.errors import FirmwareImageError

EM_AVR = 83
_MACHINES = {3: "Intel 80386", 40: "ARM", 62: "x86-64", 183: "AArch64", 243: "RISC-V"}


def _sections(data: bytes, endian: str) -> dict[str, bytes]:
    (shoff,) = struct.unpack_from(endian + "I", data, 32)
    shentsize, shnum, shstrndx = struct.unpack_from(endian + "HHH", data, 46)
    if not shoff or shstrndx >= shnum or shoff + shnum * shentsize > len(data):
        return {}
    hdrs = [
        struct.unpack_from(endian + "IIIIIIIIII", data, shoff + i * shentsize) for i in range(shnum)
    ]
    stroff, strsize = hdrs[shstrndx][4], hdrs[shstrndx][5]
    names = data[stroff : stroff + strsize]
    out = {}
    for h in hdrs:
        name = names[h[0] : names.find(b"\0", h[0])].decode(errors="replace")
        out[name] = data[h[4] : h[4] + h[5]] if h[1] != 8 else b""  # SHT_NOBITS
    return out


def _mmcu_name(sec: bytes) -> str | None:
    """simavr's .mmcu section: (tag u8, length u8, data) records; tag 1 is the name."""
    i = 0
    while i + 2 <= len(sec):
        tag, n = sec[i], sec[i + 1]
        if tag == 1:
            return sec[i + 2 : i + 2 + n].split(b"\0")[0].decode(errors="replace")
        if n == 0:
            break
        i += 2 + n
    return None


def _note_device(sec: bytes, endian: str) -> tuple[str, int] | None:
    """avr-gcc's .note.gnu.avr.deviceinfo: (name, flash size) of the -mmcu device."""
    if len(sec) < 12:
        return None
    namesz, descsz, _type = struct.unpack_from(endian + "III", sec, 0)
    desc = sec[12 + ((namesz + 3) & ~3) :][:descsz]
    if len(desc) < 28:
        return None
    flash_size = struct.unpack_from(endian + "I", desc, 4)[0]
    # the offset table's length in bytes, this length word included (avr-gcc writes 8: one
    # offset, of the device name in the string table that follows)
    n_off = struct.unpack_from(endian + "I", desc, 24)[0] // 4 - 1
    if n_off == 0 or len(desc) < 28 + 4 * n_off:
        return None
    offs = struct.unpack_from(endian + f"{n_off}I", desc, 28)
    strtab = desc[28 + 4 * n_off :]
    name = strtab[offs[0] :].split(b"\0")[0].decode(errors="replace")
    return name, flash_size


def check_elf(path: str | Path, board: BoardMap = APM26) -> Path:
    """Refuse what the board cannot run, saying why; returns the resolved path."""
    p = Path(path)
    if not p.exists():
        raise FirmwareImageError(f"{p}: no such file (build it with make -C firmware firmware)")
    if not p.is_file():
        raise FirmwareImageError(f"{p}: not a file")
    data = p.read_bytes()
    if len(data) < 52 or data[:4] != b"\x7fELF":
        raise FirmwareImageError(f"{p}: not an ELF file (no \\x7fELF magic)")
    endian = "<" if data[5] == 1 else ">"
    (machine,) = struct.unpack_from(endian + "H", data, 18)
    if machine != EM_AVR:
        what = _MACHINES.get(machine, "unknown")
        raise FirmwareImageError(
            f"{p}: not an AVR ELF (e_machine {machine}, {what}; an AVR firmware has {EM_AVR})"
        )
    if data[4] != 1:
        raise FirmwareImageError(f"{p}: an AVR ELF must be 32-bit (ELFCLASS32)")
    mcu = board.mcu
    secs = _sections(data, endian)
    named = _mmcu_name(secs[".mmcu"]) if ".mmcu" in secs else None
    if named is not None:
        if named != mcu.name:
            raise FirmwareImageError(
                f"{p}: built for {named} (.mmcu section), the board has an {mcu.name}"
            )
        return p
    note = _note_device(secs.get(".note.gnu.avr.deviceinfo", b""), endian)
    if note is not None:
        name, flash = note
        if name != mcu.name:
            raise FirmwareImageError(
                f"{p}: built for {name} (avr-gcc -mmcu, .note.gnu.avr.deviceinfo), "
                f"the board has an {mcu.name}"
            )
        if flash != mcu.flash_bytes:
            raise FirmwareImageError(
                f"{p}: device note says {flash} B flash, not {mcu.flash_bytes}"
            )
        return p
    # no MCU marking: the architecture and the image size must fit
    (e_flags,) = struct.unpack_from(endian + "I", data, 36)
    arch = e_flags & 0x7F
    size = sum(len(secs.get(s, b"")) for s in (".text", ".data"))
    vec = len(secs.get(".vectors", b""))
    checked = (
        f"checked: e_flags architecture avr{arch} (an {mcu.name} is avr{mcu.avr_arch}), "
        f"flash image {size} B (the {mcu.name} has {mcu.flash_bytes})"
    )
    if arch != mcu.avr_arch or size > mcu.flash_bytes or vec > 4 * mcu.vectors:
        raise FirmwareImageError(f"{p}: no MCU marking in the ELF and it does not fit: {checked}")
    return p
