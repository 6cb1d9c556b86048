# quadlink: `make demo` runs the main job on the emulator, `make test` runs the tests.
# Both create the virtualenv on first use.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# Type-checked: every package whose modules decide (the cores) and the shells around them that
# are typed; the TUI and the command lines are not (yet).
CORES  := groundstation/protocol groundstation/control groundstation/station groundstation/mocap \
          groundstation/mcaplog groundstation/scenarios groundstation/runtime groundstation/replay \
          groundstation/headless groundstation/figures groundstation/mavlink groundstation/keys \
          groundstation/bus.py \
          firmware_emu/physics firmware_emu/coupling firmware_emu/autopilot firmware_emu/link \
          firmware_emu/scenarios firmware_emu/sim firmware_emu/serve firmware_emu/regression \
          firmware_emu/hil firmware_emu/faults firmware_emu/sweep firmware_emu/tune

.PHONY: demo sim test test-fast lint typecheck pytest bench clean venv firmware

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The operator's TUI on two emulated vehicles (ptys, 5 s calibration), a coupling pair (s:
# scenarios); ctrl+q quits.
demo: $(STAMP)
	$(VENV)/bin/groundstation --emulate --vehicles 2 --pair quad1:quad2

# Headless: a lockstep scenario, its log, CSV and figure in logs/.
sim: $(STAMP)
	$(VENV)/bin/firmware-emu sim point-to-point --seed 1 --out logs/demo.mcap

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

typecheck: $(STAMP)
	$(VENV)/bin/mypy $(CORES)

pytest: $(STAMP)
	$(VENV)/bin/pytest -n 2

# The fast tier: every test not marked slow (unit tests, no real-time flights, subprocess runs or
# seed sweeps; under a minute on two cores). No lint, type check or AVR build.
test-fast: $(STAMP)
	$(VENV)/bin/pytest -n 2 -m "not slow"

firmware: $(STAMP)
	$(MAKE) -C firmware PYTHON=$(abspath $(PY))

test: lint typecheck firmware pytest

bench: $(STAMP)
	$(PY) benchmarks/lockstep_speed.py

clean:
	$(MAKE) -C firmware clean
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache

include fuzzing/fuzz.mk
