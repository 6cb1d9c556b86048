# quadlink: `make demo` runs the main job on the emulator, `make test` runs the tests.
# Both create the virtualenv on first use.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
CORES  := groundstation/control groundstation/protocol groundstation/station.py \
          groundstation/estimation.py groundstation/mcaplog groundstation/bus.py \
          groundstation/config.py groundstation/validation.py groundstation/runtime_stats.py \
          groundstation/runtime_core.py groundstation/runtime_requests.py groundstation/runtime_downlink.py \
          groundstation/runtime_vehicle.py groundstation/runtime_loop.py \
          groundstation/flightscript.py groundstation/flightscript_runner.py \
          groundstation/replay_truth.py groundstation/replay_fold.py groundstation/replay.py groundstation/replay_tracks.py \
          firmware_emu/dynamics.py firmware_emu/vehicles.py firmware_emu/imu.py \
          firmware_emu/autopilot.py firmware_emu/autopilot_calibration.py \
          firmware_emu/autopilot_control.py firmware_emu/autopilot_params.py \
          firmware_emu/autopilot_types.py firmware_emu/world.py firmware_emu/sim.py \
          firmware_emu/scenarios firmware_emu/coupling.py firmware_emu/capture.py \
          firmware_emu/aero.py firmware_emu/wake.py firmware_emu/impact.py \
          firmware_emu/world_coupling.py firmware_emu/sim_coupling.py firmware_emu/rotations.py \
          firmware_emu/sim_overrides.py \
          firmware_emu/link_model.py firmware_emu/firmware.py firmware_emu/sim_link.py \
          groundstation/fleet.py groundstation/station_types.py groundstation/scenarios \
          firmware_emu/compare.py

.PHONY: demo sim test lint typecheck pytest bench clean venv firmware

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

firmware: $(STAMP)
	$(MAKE) -C firmware PYTHON=$(abspath $(PY))

test: lint typecheck firmware pytest

bench: $(STAMP)
	$(PY) benchmarks/lockstep_speed.py

clean:
	$(MAKE) -C firmware clean
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
