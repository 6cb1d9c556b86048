# Coverage-guided fuzzing of the Python side with atheris (fuzzing/README.md). Included by the
# top-level Makefile.
#
#   make fuzz-python    fuzz every target for FUZZ_PY_SECONDS (default 60) from its seeds
#                       (fuzzing/corpus/<t>), regression inputs (tests/fuzzing/regressions/<t>)
#                       and working corpus (build/fuzzing/corpus/<t>, kept between runs; the
#                       first two where they exist: libFuzzer stops at a missing one); a
#                       finding stops the run and is saved in build/fuzzing/artifacts/<t>/

FUZZ_PY_TARGETS := telemetry flight_script pair_json sweep_spec
FUZZ_PY_SECONDS ?= 60

.PHONY: fuzz-python

fuzz-python: $(STAMP)
	@for t in $(FUZZ_PY_TARGETS); do \
	  mkdir -p build/fuzzing/corpus/$$t build/fuzzing/artifacts/$$t || exit 1; \
	  echo "== fuzz_$$t.py: $(FUZZ_PY_SECONDS) s"; \
	  $(PY) fuzzing/fuzz_$$t.py -max_total_time=$(FUZZ_PY_SECONDS) -timeout=10 -print_final_stats=1 \
	    -artifact_prefix=build/fuzzing/artifacts/$$t/ build/fuzzing/corpus/$$t \
	    $$(ls -d fuzzing/corpus/$$t tests/fuzzing/regressions/$$t 2>/dev/null) \
	    || { echo "fuzz_$$t.py: FINDING (build/fuzzing/artifacts/$$t/)"; exit 1; }; \
	done
