"""The flight ELF on the emulated APM 2.6 (firmware_emu.hil.Chip): boot, MPU-6000 setup, ESC
pulses, telemetry on the radio UART, LEDs, watchdog resets, bad images, and the emulated
board's independence from the firmware's own pin header."""

from __future__ import annotations

import math
import shutil
import subprocess
import time
from dataclasses import replace
from pathlib import Path

import pytest

from firmware_emu.hil import APM26, Chip, FirmwareImageError, HilError
from firmware_emu.hil.build import FIRMWARE, flight_elf, make, short_calibration_elf
from groundstation.protocol.messages import Heartbeat, ResetCause, Telemetry, VehicleMode
from groundstation.protocol.parser import ground_decoder

pytestmark = pytest.mark.slow  # builds the firmware, seconds of simulated flight

HZ = 16_000_000
STEP = HZ // 200  # 5 ms
AT_REST = (0.0, 0.0, 9.80665, 25.0, 0.0, 0.0, 0.0)  # +z up in the sensor frame, level


def fly(chip: Chip, seconds: float, sample: tuple[float, ...] = AT_REST) -> list[object]:
    """Run in 5 ms lockstep steps; the ground decoder's messages."""
    dec = ground_decoder()
    out: list[object] = []
    end = chip.cycles + int(seconds * HZ)
    while chip.cycles < end:
        _, data = chip.step(chip.cycles + STEP, sample)
        out += dec.feed(data)
    return out


@pytest.fixture(scope="module")
def booted() -> tuple[Chip, list[object], dict[str, bool]]:
    chip = Chip(flight_elf())
    msgs = fly(chip, 2.5)
    return chip, msgs, chip.leds()


def test_the_firmware_configures_the_mpu6000_as_the_datasheet_says(booted) -> None:
    chip, _, _ = booted
    writes = chip.mpu_writes()
    last = {reg: val for _, reg, val in writes}
    assert writes[0][1:] == (0x6B, 0x80)  # device reset first
    assert last[0x6B] & 0x40 == 0  # awake
    assert last[0x6B] & 0x07 in (1, 2, 3)  # a gyro PLL clock (3: z gyro)
    dlpf = last[0x1A] & 0x07
    assert dlpf == 3  # DLPF_CFG 3: gyro 42 Hz, accel 44 Hz [RM 4.3]
    gyro_rate = 8000 if dlpf in (0, 7) else 1000
    assert gyro_rate / (1 + last[0x19]) == 200.0  # sample rate 200 Hz
    assert (last[0x1B] >> 3) & 3 == 3  # FS_SEL 3: +-2000 deg/s
    assert (last[0x1C] >> 3) & 3 == 2  # AFS_SEL 2: +-8 g
    assert last[0x37] & 0x20 and last[0x37] & 0x10  # latched DRDY, cleared on any read
    assert last[0x38] & 0x01  # data-ready interrupt enabled
    # every write is at most 1 MHz SPI and in mode 0/3; the WHO_AM_I answer let it on: bursts
    st = chip.stats()
    assert st["spi_bad_mode"] == 0 and st["spi_write_too_fast"] == 0
    fly(chip, 0.5)
    st1 = chip.stats()
    assert st1["mpu_samples"] - st["mpu_samples"] == 100  # data-ready at 200 Hz
    assert st1["mpu_reads_burst"] - st["mpu_reads_burst"] == 100  # one burst read each


def test_esc_outputs_pulse_at_490_hz_with_the_idle_width_when_disarmed(booted) -> None:
    chip, _, _ = booted
    n0, c0 = chip.pulse_counts(), chip.cycles
    fly(chip, 1.0)
    n1, c1 = chip.pulse_counts(), chip.cycles
    for k in range(4):
        rate = (n1[k] - n0[k]) / ((c1 - c0) / HZ)
        assert rate == pytest.approx(490.0, abs=5.0), f"OUT{k + 1}"
    for k, w in enumerate(chip.pulses_us()):
        assert w == pytest.approx(1000.0, abs=1.0), f"OUT{k + 1}: {w} us"


def test_telemetry_and_heartbeats_parse_on_the_ground_decoder(booted) -> None:
    chip, msgs, _ = booted
    tel = [m for m in msgs if isinstance(m, Telemetry)]
    hb = [m for m in msgs if isinstance(m, Heartbeat)]
    assert 20 <= len(tel) <= 25  # 10 Hz over 2.3 s after setup
    assert 2 <= len(hb) <= 3  # 1 Hz
    last = tel[-1]
    assert last.mode == VehicleMode.CALIBRATING and last.led_on and not last.armed
    # delay 40 s + window 1 s from the boot time setup() hands the core (after mpu_init's
    # 0.2 s of delays)
    assert last.calibration_remaining_s == pytest.approx(41.0 - (last.t - 0.2035), abs=0.1)
    assert last.loop_rate_hz == pytest.approx(200.0, abs=1.0)
    assert last.pulses_us == (1000.0, 1000.0, 1000.0, 1000.0)
    assert last.reset_cause == ResetCause.POWER_ON
    assert chip.stats()["uart_baud_fw"] == 19230  # UBRR 103, U2X: 19200 - 0.16 %


def test_leds_show_calibrating(booted) -> None:
    _, _, leds = booted
    assert leds == {"a_red": True, "b_yellow": False, "c_blue": False}


def test_short_calibration_elf_calibrates_and_reads_the_gyro_through_the_full_scale() -> None:
    chip = Chip(short_calibration_elf())
    fly(chip, 3.4)  # 2 s delay + 1 s window
    assert not chip.leds()["a_red"]
    rate = 0.3  # rad/s about the sensor's x axis, after calibration
    msgs = fly(chip, 0.5, (0.0, 0.0, 9.80665, 25.0, rate, 0.0, 0.0))
    tel = [m for m in msgs if isinstance(m, Telemetry)]
    assert tel and all(m.mode == VehicleMode.DISARMED for m in tel)
    p, q, r = tel[-1].rates
    # 0.3 rad/s = 281.9 LSB at 16.4 LSB/(deg/s); the telemetry quantises rates
    assert math.hypot(p, q, r) == pytest.approx(rate, rel=0.02)


def test_the_only_difference_of_the_test_elf_is_the_calibration_constant() -> None:
    def image(elf: Path) -> bytes:
        out = elf.with_suffix(".bin")
        subprocess.run(
            ["avr-objcopy", "-O", "binary", "-R", ".eeprom", str(elf), str(out)], check=True
        )
        return out.read_bytes()

    a, b = image(flight_elf()), image(short_calibration_elf())
    assert len(a) == len(b)
    diff = [i for i in range(len(a)) if a[i] != b[i]]
    assert 1 <= len(diff) <= 4 and diff[-1] - diff[0] < 4  # one float (40.0f -> 2.0f)


def test_watchdog_reset_is_recorded_and_mcusr_shows_wdrf() -> None:
    """The firmware's own board/watchdog.o in bench/wdt_test.cpp (UART0 at 1 Mbit/s, UBRR 0)."""
    make("wdt-test")
    board = replace(APM26, radio_baud=1_000_000)
    chip = Chip(FIRMWARE / "build" / "avr" / "wdt_test.elf", board=board)
    out = b""
    while chip.state in ("running", "sleeping") and chip.cycles < 2 * HZ:
        chip.run_until(chip.cycles + STEP)
        out += chip.uart_read()
    assert chip.state == "done"  # cli + sleep at the end
    resets = chip.resets()
    assert [c for _, c in resets] == ["watchdog"]
    text = out.decode(errors="replace")
    assert "cause=8" in text  # WDRF (bit 3) as .init3 found MCUSR after the reset
    assert "reset_loop" not in text
    assert chip.stats()["wdrf_set_by_harness"] == 0  # simavr sets WDRF itself


def test_bad_images_are_refused(tmp_path: Path) -> None:
    with pytest.raises(FirmwareImageError, match="no such file"):
        Chip(tmp_path / "missing.elf")
    txt = tmp_path / "x.elf"
    txt.write_text("hello")
    with pytest.raises(FirmwareImageError, match="not an ELF"):
        Chip(txt)
    with pytest.raises(FirmwareImageError, match=r"not an AVR ELF \(e_machine 62"):
        Chip("/bin/ls")
    src = tmp_path / "m.c"
    src.write_text("int main(void) { for (;;) {} }\n")
    other = tmp_path / "m328p.elf"
    subprocess.run(["avr-gcc", "-mmcu=atmega328p", "-Os", str(src), "-o", str(other)], check=True)
    with pytest.raises(FirmwareImageError, match="built for atmega328p"):
        Chip(other)
    assert issubclass(FirmwareImageError, HilError)


def test_the_loop_idles_asleep_and_wakes_at_the_data_ready_edge() -> None:
    """Between iterations the firmware sleeps (board.cpp: SLEEP_MODE_IDLE) and the MPU's INT6
    edge wakes it: the sample is read ~400 cycles (25 us) after data-ready on average. Woken
    only by timer0's 1.024 ms tick it would be ~8,200 cycles (half a tick) on average."""
    chip = Chip(flight_elf())
    fly(chip, 1.0)  # past setup()
    before = chip.stats()
    asleep = 0
    for _ in range(2000):  # 2 s, 1 ms steps: how often a step ends with the CPU asleep
        chip.run_until(chip.cycles + HZ // 1000)
        asleep += chip.state == "sleeping"
    after = chip.stats()
    reads = after["drdy_reads"] - before["drdy_reads"]
    mean = (after["drdy_latency_sum_cyc"] - before["drdy_latency_sum_cyc"]) / reads
    print(f"\n{reads} samples read {mean:.0f} cycles after data-ready on average; "
          f"asleep at {asleep} of 2000 step ends")  # fmt: skip
    assert reads >= 390  # 200 Hz, every sample read
    assert mean < 1000
    assert asleep > 1000  # the loop uses well under half of its period at rest


def test_speed_of_5ms_steps() -> None:
    chip = Chip(flight_elf())
    fly(chip, 0.3)
    t0, c0 = time.perf_counter(), chip.cycles
    fly(chip, 2.0)
    ratio = (chip.cycles - c0) / HZ / (time.perf_counter() - t0)
    print(f"simulated s per wall s, 5 ms steps: {ratio:.2f}")
    assert ratio > 0.8  # ~2x on an idle 2-core machine; shared CI runners are slower


def test_a_wrong_chip_select_in_the_firmware_is_noticed_by_the_board(tmp_path: Path) -> None:
    """The emulator's pins are its own (board.py): a firmware whose MPU CS is on PB4 instead of
    PB0 gets no answer from the MPU-6000 (WHO_AM_I reads 0xFF), so it reports no IMU."""
    copy = tmp_path / "firmware"
    shutil.copytree(FIRMWARE, copy, ignore=shutil.ignore_patterns("build", "__pycache__"))
    pins = copy / "board" / "apm26_pins.h"
    text = pins.read_text()
    assert "#define MPU_CS_BIT PB0" in text
    pins.write_text(text.replace("#define MPU_CS_BIT PB0", "#define MPU_CS_BIT PB4"))
    make("firmware", firmware=copy)
    bad = Chip(copy / "build" / "avr" / "quadlink_apm.elf")
    msgs = fly(bad, 1.5)
    st = bad.stats()
    assert st["spi_bytes"] > 0 and st["spi_bytes_to_mpu"] == 0  # the chip never selected
    assert bad.mpu_writes() == [] and st["mpu_reads_burst"] == 0
    assert bad.mpu_register(0x6B) == 0x40  # still asleep at its reset value
    tel = [m for m in msgs if isinstance(m, Telemetry)]
    assert tel and all(m.rates == (0.0, 0.0, 0.0) for m in tel)
    # the firmware's no-IMU state: the red LED blinks (2^18 us), the real IMU holds it on
    reds = []
    for _ in range(8):
        fly(bad, 0.13)
        reds.append(bad.leds()["a_red"])
    assert True in reds and False in reds
    good = Chip(flight_elf())
    fly(good, 0.5)
    assert len(good.mpu_writes()) == 10 and good.stats()["mpu_reads_burst"] > 50


def test_closed_chip_refuses() -> None:
    chip = Chip(flight_elf())
    chip.close()
    with pytest.raises(HilError, match="closed"):
        chip.run_until(1000)


def test_a_missing_esc_output_in_the_firmware_is_noticed_by_the_board(tmp_path: Path) -> None:
    """OUT1 is PB6 on the board (board.py); a firmware that leaves PB6 an input drives no ESC."""
    copy = tmp_path / "firmware"
    shutil.copytree(FIRMWARE, copy, ignore=shutil.ignore_patterns("build", "__pycache__"))
    pins = copy / "board" / "apm26_pins.h"
    text = pins.read_text()
    old = "#define ESC_T1_BITS (_BV(PB6) | _BV(PB5))"
    assert old in text
    pins.write_text(text.replace(old, "#define ESC_T1_BITS (_BV(PB5))"))
    make("firmware", firmware=copy)
    chip = Chip(copy / "build" / "avr" / "quadlink_apm.elf")
    fly(chip, 1.0)
    n = chip.pulse_counts()
    assert n[0] == 0 and math.isnan(chip.pulses_us()[0])  # OUT1 never driven
    assert all(480 <= c <= 500 for c in n[1:])  # ~490 Hz for 1 s on OUT2..OUT4


def test_a_key_written_to_the_eeprom_as_a_programmer_would_turns_authentication_on() -> None:
    """`Chip.eeprom_write` (what `avrdude -U eeprom:w` does to a board) before boot: the ELF
    reads the record at `setup()` and takes sealed frames only; a fresh chip's EEPROM is
    erased (0xFF) and a write outside the ATmega2560's 4 KiB is refused."""
    from groundstation.protocol import auth, v2
    from groundstation.protocol.messages import Command, CommandAck, CommandKind

    key = bytes(range(16))
    with Chip(short_calibration_elf()) as chip:
        assert chip.eeprom_read(0, 26) == b"\xff" * 26  # erased, as shipped
        with pytest.raises(HilError, match="outside"):
            chip.eeprom_write(4090, bytes(26))
        chip.eeprom_write(0, auth.eeprom_record(key, 100))
        assert chip.eeprom_read(0, 26) == auth.eeprom_record(key, 100)
        fly(chip, 3.6)  # calibrated (2 s delay + 1 s window)
        arm = Command(CommandKind.ARM, 1)
        chip.uart_write(v2.encode(arm))  # unsealed: refused without an ack
        msgs = fly(chip, 0.4)
        assert not [m for m in msgs if isinstance(m, CommandAck)]
        assert not [m for m in msgs if isinstance(m, Telemetry)][-1].armed
        chip.uart_write(auth.AuthEncoder(key, 101).encode(arm))
        msgs = fly(chip, 0.4)
        acks = [m for m in msgs if isinstance(m, CommandAck)]
        assert len(acks) == 1 and acks[0].accepted
        assert [m for m in msgs if isinstance(m, Telemetry)][-1].armed
    with Chip(short_calibration_elf()) as plain:  # no record: sealed frames refused,
        fly(plain, 3.6)  # unsealed ones taken as before
        plain.uart_write(auth.AuthEncoder(key, 101).encode(arm))
        assert not [m for m in fly(plain, 0.4) if isinstance(m, Telemetry)][-1].armed
        plain.uart_write(v2.encode(arm))
        assert [m for m in fly(plain, 0.4) if isinstance(m, Telemetry)][-1].armed
