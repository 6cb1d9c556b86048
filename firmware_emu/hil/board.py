"""The APM 2.6's pin, timer and register map, as the emulator wires it (not the firmware's).

Written from the documents, never from ``firmware/board/apm26_pins.h``: if the firmware puts
a signal on the wrong pin, the emulated board does not follow it, and the flight shows it
(no IMU answer, no ESC pulses). Sources, cited per field:

- [M2560] Atmel ATmega640/1280/2560 datasheet, doc2549, section "Register Summary" (I/O and
  extended I/O addresses), "Alternate Port Functions" (OCnx pins), "MCUSR", "USART", "SPI".
- [MPU] InvenSense MPU-6000/6050 Product Specification PS-MPU-6000A-00 rev 3.4 and Register
  Map RM-MPU-6000A-00 rev 4.2 (the model's registers are in firmware/hil/mpu6000.c).
- [HAL] ArduPilot's APM2 HAL, libraries/AP_HAL_AVR: ``SPIDevices_APM2.cpp`` (MPU-6000 CS on
  PB0 "D53", MS5611 CS PG1 "D40", dataflash on USART3-SPI CS PA6 "D28"),
  ``AP_InertialSensor_MPU6000.cpp`` (data-ready on INT6 = PE6), ``RCOutput_APM2.cpp``
  (OUT1 OC1B PB6, OUT2 OC1A PB5, OUT3 OC4C PH5, OUT4 OC4B PH4; 490 Hz default), ``GPIO_APM2``
  / ArduCopter ``config.h`` for APM2 (A_LED_PIN 27 = PA5, B_LED_PIN 26 = PA4, C_LED_PIN 25 =
  PA3, active low: LED_ON LOW; USB_MUX_PIN 23 = PA1, high while USB is connected).
- [SCH] APM 2.5/2.6 schematic: the XBee/telemetry port on UART0 through the USB multiplexer.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Pin:
    """A pin of the ATmega2560: port letter and bit."""

    port: str  # "A".."L"
    bit: int  # 0..7

    def __str__(self) -> str:
        return f"P{self.port}{self.bit}"


@dataclass(frozen=True)
class EscOutput:
    """One ESC output: its pin and the compare unit that drives it ([M2560] alt. functions)."""

    pin: Pin
    timer: str  # "1", "3", "4", "5"
    channel: str  # "A", "B", "C"


# [M2560] Register Summary: PINx data-space addresses (DDRx = PINx + 1, PORTx = PINx + 2).
_PIN_ADDR = {
    "A": 0x20, "B": 0x23, "C": 0x26, "D": 0x29, "E": 0x2C, "F": 0x2F, "G": 0x32,
    "H": 0x100, "J": 0x103, "K": 0x106, "L": 0x109,
}  # fmt: skip
# [M2560] TCCRnA per 16-bit timer (COMnA1:0 bits 7:6, COMnB 5:4, COMnC 3:2).
_TCCRA = {"1": 0x80, "3": 0x90, "4": 0xA0, "5": 0x120}


@dataclass(frozen=True)
class McuMap:
    """The ATmega2560's registers the board harness touches ([M2560] Register Summary)."""

    name: str = "atmega2560"  # simavr core
    cpu_hz: int = 16_000_000  # the APM 2.6's crystal
    flash_bytes: int = 262_144
    vectors: int = 57  # interrupt vectors, 4 bytes each: 0x000..0x0E3
    avr_arch: int = 6  # e_flags & 0x7F: avr6 (256 KB flash, 3-byte PC)
    pin_addr: dict[str, int] = field(default_factory=lambda: dict(_PIN_ADDR))
    tccra: dict[str, int] = field(default_factory=lambda: dict(_TCCRA))
    spcr: int = 0x4C  # SPCR, SPSR 0x4D, SPDR 0x4E
    spsr: int = 0x4D
    spdr: int = 0x4E
    mcusr: int = 0x54  # MCUSR: PORF bit 0, EXTRF 1, BORF 2, WDRF 3, JTRF 4
    mcusr_porf_bit: int = 0
    mcusr_wdrf_bit: int = 3
    # USART0: UCSR0A 0xC0 (U2X0 bit 1), UCSR0B 0xC1 (RXEN0 bit 4), UCSR0C 0xC2, UBRR0 0xC4/5
    ucsra: int = 0xC0
    ucsrb: int = 0xC1
    ucsrc: int = 0xC2
    ubrrl: int = 0xC4
    ubrrh: int = 0xC5
    uart_name: str = "0"  # simavr's name of USART0
    spi_name: str = "0"


@dataclass(frozen=True)
class BoardMap:
    """Where each board signal is on the chip ([HAL], [SCH]) and what the board's parts are."""

    mcu: McuMap = field(default_factory=McuMap)
    mpu_cs: Pin = Pin("B", 0)  # [HAL] SPIDevices_APM2: MPU-6000 CS = PB0 (D53)
    mpu_drdy: Pin = Pin("E", 6)  # [HAL] AP_InertialSensor_MPU6000 on APM2: INT6 = PE6
    esc: tuple[EscOutput, EscOutput, EscOutput, EscOutput] = (
        EscOutput(Pin("B", 6), "1", "B"),  # [HAL] RCOutput_APM2: OUT1 = OC1B (PB6)
        EscOutput(Pin("B", 5), "1", "A"),  # OUT2 = OC1A (PB5)
        EscOutput(Pin("H", 5), "4", "C"),  # OUT3 = OC4C (PH5)
        EscOutput(Pin("H", 4), "4", "B"),  # OUT4 = OC4B (PH4)
    )
    led_a_red: Pin = Pin("A", 5)  # [HAL] A_LED_PIN 27 (PA5)
    led_b_yellow: Pin = Pin("A", 4)  # B_LED_PIN 26 (PA4)
    led_c_blue: Pin = Pin("A", 3)  # C_LED_PIN 25 (PA3)
    led_active_low: bool = True  # [HAL] LED_ON = LOW on APM2
    usb_mux: Pin = Pin("A", 1)  # [HAL] USB_MUX_PIN 23 (PA1): high = USB connected
    usb_connected: bool = False  # so the telemetry port (UART0) is connected to the XBee
    radio_baud: int = 19_200  # the XBee's configured rate (the thesis: 19200 baud)
    mpu_int_pulse_us: int = 50  # [MPU] INT pulse width when LATCH_INT_EN = 0

    def __post_init__(self) -> None:
        pins = [self.mpu_cs, self.mpu_drdy, self.led_a_red, self.led_b_yellow]
        pins += [self.led_c_blue, self.usb_mux] + [e.pin for e in self.esc]
        for p in pins:
            if p.port not in self.mcu.pin_addr or not 0 <= p.bit <= 7:
                raise ValueError(f"{p}: no such pin on the {self.mcu.name}")
        for e in self.esc:
            if e.timer not in self.mcu.tccra or e.channel not in "ABC":
                raise ValueError(f"OC{e.timer}{e.channel}: no such compare unit")


APM26 = BoardMap()
