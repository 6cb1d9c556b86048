# quadlink firmware for the APM 2.6 (ATmega2560 @ 16 MHz).
#
#   make            firmware ELF + HEX, size report against the budget, cycle budget under simavr
#   make firmware   ELF + HEX + size check only
#   make host       the core as a host shared library (for tests/test_firmware_*.py)
#   make bench      the simavr cycle-count harness (ELF)
#   make cycles     run the harness under simavr; fails above CYCLE_BUDGET_PCT of 80,000 cycles
#   make wdt-test   the simavr watchdog harness (ELF; board/watchdog.o + bench/wdt_test.cpp)
#   make wdt-sim    run it under simavr (tests/firmware/test_firmware_watchdog.py checks its output)
#   make hil       the board emulator: build/host/libqlhil.so (hil/*.c on libsimavr)
#   make hil-test-elf   the flight ELF with a short calibration (build/avr-hil/quadlink_apm.elf;
#                  the one difference: -DQL_CALIBRATION_DELAY_S=$(HIL_TEST_CAL_S))
#   make hil-hang-elf   the test ELF plus a hang on demand (build/avr-hil-hang/; -DQL_TEST_HANG,
#                  the watchdog test's hook; never in the flight ELF)
#   make clean
#
# Toolchain: Debian's gcc-avr, avr-libc, arduino-core-avr (the Arduino core is compiled from
# /usr/share/arduino/hardware/arduino/avr), simavr for the cycle count. No arduino-mk.

MCU        ?= atmega2560
F_CPU      ?= 16000000UL
ARDUINO    ?= /usr/share/arduino/hardware/arduino/avr
VARIANT    ?= mega
# Budgets. Flash = .text + .data (the ATmega2560 has 256 KB; the issue caps the budget at 64 KB).
# RAM = .data + .bss (8 KB SRAM, the rest is stack; cap 4 KB). Cycles: % of one 200 Hz period.
FLASH_BUDGET ?= 32768
RAM_BUDGET   ?= 3072
CYCLE_BUDGET_PCT ?= 50
PYTHON     ?= python3

# V=1 shows the full commands
Q := $(if $(V),,@)
BUILD  := build
AVRDIR := $(BUILD)/avr
HOSTDIR := $(BUILD)/host

CC      := avr-gcc
CXX     := avr-g++
OBJCOPY := avr-objcopy
SIZE    := avr-size
HOSTCXX ?= g++

CORE_SRC  := $(filter-out core/host_api.cpp,$(wildcard core/*.cpp))
CORE_HDR  := $(wildcard core/*.h)
BOARD_SRC := $(wildcard board/*.cpp)
ARD_CORE  := $(ARDUINO)/cores/arduino
ARD_C     := $(wildcard $(ARD_CORE)/*.c)
ARD_CXX   := $(wildcard $(ARD_CORE)/*.cpp)
ARD_S     := $(wildcard $(ARD_CORE)/*.S)

COMMON   := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -g -Wall -Wextra -ffunction-sections -fdata-sections
ARDDEFS  := -DARDUINO=10807 -DARDUINO_AVR_MEGA2560 -DARDUINO_ARCH_AVR \
            -DSERIAL_RX_BUFFER_SIZE=128 -DSERIAL_TX_BUFFER_SIZE=128
INC      := -I. -Icore -I$(ARD_CORE) -I$(ARDUINO)/variants/$(VARIANT)
CFLAGS   := $(COMMON) -std=gnu11
CXXFLAGS := $(COMMON) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -fno-rtti \
            -DDECIMAL_DIG=__DECIMAL_DIG__
LDFLAGS  := -mmcu=$(MCU) -Os -Wl,--gc-sections
# the Arduino core is not ours: its warnings are not fixed here
ARD_FLAGS := -w -fpermissive

CORE_OBJ  := $(patsubst core/%.cpp,$(AVRDIR)/core/%.o,$(CORE_SRC))
BOARD_OBJ := $(patsubst board/%.cpp,$(AVRDIR)/board/%.o,$(BOARD_SRC))
ARD_OBJ   := $(patsubst $(ARD_CORE)/%,$(AVRDIR)/arduino/%.o,$(ARD_C) $(ARD_CXX) $(ARD_S))
SKETCH_OBJ := $(AVRDIR)/quadlink_apm.o
ELF := $(AVRDIR)/quadlink_apm.elf
HEX := $(AVRDIR)/quadlink_apm.hex
BENCH_ELF := $(AVRDIR)/bench.elf
WDT_ELF := $(AVRDIR)/wdt_test.elf
HOSTLIB := $(HOSTDIR)/libquadlink_core.so

.PHONY: all firmware host bench cycles size wdt-test wdt-sim clean
.DELETE_ON_ERROR:

all: firmware cycles

firmware: $(HEX) size

host: $(HOSTLIB)

bench: $(BENCH_ELF)

wdt-test: $(WDT_ELF)

# ---------------------------------------------------------------- AVR
$(AVRDIR)/core/%.o: core/%.cpp $(CORE_HDR) | $(AVRDIR)/core
	@$(if $(V),:,echo '  CXX     $@')
	$(Q)$(CXX) $(CXXFLAGS) -Werror -Icore -c $< -o $@

$(AVRDIR)/board/%.o: board/%.cpp $(wildcard board/*.h) $(CORE_HDR) | $(AVRDIR)/board
	@$(if $(V),:,echo '  CXX     $@')
	$(Q)$(CXX) $(CXXFLAGS) $(ARDDEFS) $(INC) -Werror -c $< -o $@

$(SKETCH_OBJ): quadlink_apm.ino $(wildcard board/*.h) $(CORE_HDR) | $(AVRDIR)
	@$(if $(V),:,echo '  CXX     $@')
	$(Q)$(CXX) $(CXXFLAGS) $(ARDDEFS) $(INC) -Werror -x c++ -c $< -o $@

$(AVRDIR)/arduino/%.c.o: $(ARD_CORE)/%.c | $(AVRDIR)/arduino
	@$(if $(V),:,echo '  CC      $@')
	$(Q)$(CC) $(CFLAGS) $(ARDDEFS) $(INC) $(ARD_FLAGS:-fpermissive=) -c $< -o $@

$(AVRDIR)/arduino/%.cpp.o: $(ARD_CORE)/%.cpp | $(AVRDIR)/arduino
	@$(if $(V),:,echo '  CXX     $@')
	$(Q)$(CXX) $(CXXFLAGS) $(ARDDEFS) $(INC) $(ARD_FLAGS) -c $< -o $@

$(AVRDIR)/arduino/%.S.o: $(ARD_CORE)/%.S | $(AVRDIR)/arduino
	@$(if $(V),:,echo '  CC      $@')
	$(Q)$(CC) -mmcu=$(MCU) -DF_CPU=$(F_CPU) $(ARDDEFS) $(INC) -x assembler-with-cpp -c $< -o $@

$(AVRDIR)/libarduino.a: $(ARD_OBJ)
	@$(if $(V),:,echo '  AR      $@')
	$(Q)avr-gcc-ar rcs $@ $^ 2>/dev/null || avr-ar rcs $@ $^

$(ELF): $(SKETCH_OBJ) $(CORE_OBJ) $(BOARD_OBJ) $(AVRDIR)/libarduino.a
	@$(if $(V),:,echo '  LD      $@')
	$(Q)$(CXX) $(LDFLAGS) -o $@ $(SKETCH_OBJ) $(CORE_OBJ) $(BOARD_OBJ) $(AVRDIR)/libarduino.a -lm

$(HEX): $(ELF)
	@$(if $(V),:,echo '  HEX     $@')
	$(Q)$(OBJCOPY) -O ihex -R .eeprom $< $@

# Size report and budget: flash = .text + .data, RAM = .data + .bss (+ .noinit).
size: $(ELF)
	@$(SIZE) $(ELF)
	@$(SIZE) -A $(ELF) | awk -v fb=$(FLASH_BUDGET) -v rb=$(RAM_BUDGET) ' \
	  $$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} $$1==".noinit"{n=$$2} \
	  END{fl=t+d; ram=d+b+n; \
	      printf "flash: %d bytes of budget %d (%.1f %%; ATmega2560 262144)\n", fl, fb, 100*fl/fb; \
	      printf "RAM:   %d bytes of budget %d (%.1f %%; ATmega2560 8192, rest is stack)\n", ram, rb, 100*ram/rb; \
	      if (fl>fb || ram>rb) { print "FAIL: firmware over its size budget"; exit 1 } }'

# ---------------------------------------------------------------- simavr cycle budget
$(AVRDIR)/bench/%.o: bench/%.cpp bench/uart0.h bench/cycle_timer.h $(CORE_HDR) board/esc.h board/apm26_pins.h | $(AVRDIR)/bench
	@$(if $(V),:,echo '  CXX     $@')
	$(Q)$(CXX) $(CXXFLAGS) -Werror -Icore -c $< -o $@

$(BENCH_ELF): $(AVRDIR)/bench/cycles_main.o $(CORE_OBJ)
	@$(if $(V),:,echo '  LD      $@')
	$(Q)$(CXX) $(LDFLAGS) -o $@ $^ -lm

cycles: $(BENCH_ELF)
	@$(PYTHON) ../benchmarks/firmware_cycles.py --elf $(BENCH_ELF) --budget-pct $(CYCLE_BUDGET_PCT)

# ---------------------------------------------------------------- authenticated frames (PROTOCOL.md)
#   make bench-auth / cycles-auth   the cycle harness with authentication on (-DQL_BENCH_AUTH)
#   make mac-bench                  the MAC candidates' cycles (bench/mac_bench.cpp), for
#                                   ../benchmarks/auth_cost.py
#   make eeprom KEY=FILE VEHICLE=NAME   the vehicle's EEPROM key record as build/avr/NAME.eep
#                                   (groundstation keys provision; flash it with avrdude -U eeprom:w:...)
BENCH_AUTH_ELF := $(AVRDIR)/bench_auth.elf
MAC_ELF := $(AVRDIR)/mac_bench.elf
EEP_PYTHON ?= ../.venv/bin/python

.PHONY: bench-auth cycles-auth mac-bench eeprom

bench-auth: $(BENCH_AUTH_ELF)

$(AVRDIR)/bench/cycles_auth.o: bench/cycles_main.cpp bench/uart0.h bench/cycle_timer.h $(CORE_HDR) | $(AVRDIR)/bench
	@$(if $(V),:,echo '  CXX     $@')
	$(Q)$(CXX) $(CXXFLAGS) -DQL_BENCH_AUTH -Werror -Icore -c $< -o $@

$(BENCH_AUTH_ELF): $(AVRDIR)/bench/cycles_auth.o $(CORE_OBJ)
	@$(if $(V),:,echo '  LD      $@')
	$(Q)$(CXX) $(LDFLAGS) -o $@ $^ -lm

cycles-auth: $(BENCH_AUTH_ELF)
	@$(PYTHON) ../benchmarks/firmware_cycles.py --elf $(BENCH_AUTH_ELF) --budget-pct $(CYCLE_BUDGET_PCT)

mac-bench: $(MAC_ELF)

$(MAC_ELF): $(AVRDIR)/bench/mac_bench.o $(CORE_OBJ)
	@$(if $(V),:,echo '  LD      $@')
	$(Q)$(CXX) $(LDFLAGS) -o $@ $^ -lm

eeprom: | $(AVRDIR)
	@test -n "$(KEY)" -a -n "$(VEHICLE)" || { echo "usage: make eeprom KEY=path/to/NAME.key VEHICLE=NAME"; exit 2; }
	$(Q)$(EEP_PYTHON) -m groundstation keys provision $(VEHICLE) --key $(KEY) --eep $(AVRDIR)/$(VEHICLE).eep

# ---------------------------------------------------------------- simavr watchdog proof
# the firmware's own board/watchdog.o (same object as in the ELF above), no Arduino core
$(AVRDIR)/bench/wdt_test.o: board/watchdog.h

$(WDT_ELF): $(AVRDIR)/bench/wdt_test.o $(AVRDIR)/board/watchdog.o
	@$(if $(V),:,echo '  LD      $@')
	$(Q)$(CXX) $(LDFLAGS) -o $@ $^

wdt-sim: $(WDT_ELF)
	simavr -m $(MCU) -f $(F_CPU:UL=) $(WDT_ELF)

# ---------------------------------------------------------------- host library
HOSTFLAGS := -std=c++11 -O2 -fPIC -shared -ffp-contract=off -fvisibility=hidden -Wall -Wextra -Werror

$(HOSTLIB): $(wildcard core/*.cpp) $(CORE_HDR) | $(HOSTDIR)
	@$(if $(V),:,echo '  HOSTCXX $@')
	$(Q)$(HOSTCXX) $(HOSTFLAGS) -Icore $(wildcard core/*.cpp) -o $@

# ---------------------------------------------------------------- board emulator (HIL)
# firmware_emu/hil/ loads it (and builds it on demand, under the same lock as the host
# library). Only libsimavr's headers and the board map handed over at run time: never
# board/apm26_pins.h.
HOSTCC   ?= gcc
SIMAVR_INC ?= /usr/include/simavr
HILLIB   := $(HOSTDIR)/libqlhil.so
HIL_SRC  := $(wildcard hil/*.c)
HIL_HDR  := $(wildcard hil/*.h)
HILFLAGS := -std=gnu11 -O2 -fPIC -shared -fvisibility=hidden -Wall -Wextra -Werror \
            -Wno-unused-parameter
HIL_AVRDIR := $(BUILD)/avr-hil
HIL_TEST_CAL_S ?= 2.0f

.PHONY: hil hil-test-elf

hil: $(HILLIB)

$(HILLIB): $(HIL_SRC) $(HIL_HDR) | $(HOSTDIR)
	@$(if $(V),:,echo '  HOSTCC  $@')
	$(Q)$(HOSTCC) $(HILFLAGS) -I$(SIMAVR_INC) $(HIL_SRC) -o $@ -lsimavr -lm

# the flight build with one constant changed (the calibration delay), in its own object dir
hil-test-elf:
	$(Q)$(MAKE) --no-print-directory AVRDIR=$(HIL_AVRDIR) \
	  CXXFLAGS='$(CXXFLAGS) -DQL_CALIBRATION_DELAY_S=$(HIL_TEST_CAL_S)' \
	  $(HIL_AVRDIR)/quadlink_apm.hex

# the test ELF above plus the hang hook (-DQL_TEST_HANG, quadlink_apm.ino: the radio bytes
# "QL-TEST-HANG" hang loop() so the watchdog resets it); its own object dir, never the flight's
HIL_HANG_AVRDIR := $(BUILD)/avr-hil-hang

.PHONY: hil-hang-elf

hil-hang-elf:
	$(Q)$(MAKE) --no-print-directory AVRDIR=$(HIL_HANG_AVRDIR) \
	  CXXFLAGS='$(CXXFLAGS) -DQL_CALIBRATION_DELAY_S=$(HIL_TEST_CAL_S) -DQL_TEST_HANG' \
	  $(HIL_HANG_AVRDIR)/quadlink_apm.hex

# ---------------------------------------------------------------- dirs
$(AVRDIR) $(AVRDIR)/core $(AVRDIR)/board $(AVRDIR)/arduino $(AVRDIR)/bench $(HOSTDIR):
	$(Q)mkdir -p $@

clean:
	rm -rf $(BUILD)

include fuzz/fuzz.mk
