# Coverage-guided fuzzing of the firmware core (firmware/fuzz/README.md). Included by
# firmware/Makefile; paths are relative to firmware/.
#
#   make fuzz-build     the targets: build/fuzz/fuzz_{v1,v2,command,receive,auth} (clang, libFuzzer,
#                       AddressSanitizer + UndefinedBehaviorSanitizer; Debian: clang,
#                       libclang-rt-14-dev)
#   make fuzz           fuzz every target for FUZZ_SECONDS (default 60) from its seeds
#                       (fuzz/seeds/<t>), regression inputs and working corpus
#                       (build/fuzz/corpus/<t>, kept between runs); a finding stops the run
#                       and is saved as build/fuzz/artifacts/<t>/crash-*|timeout-*|leak-*
#   make fuzz-regress   run every target once over its regression inputs and seeds (no fuzzing)
#   make fuzz-seeds     add to fuzz/seeds/ what MCAP logs (FUZZ_LOGS, default ../logs/*.mcap) cover
#                       beyond it (fuzz/seed_corpus.py, then libFuzzer -merge=1)
#
# A finding becomes a file in ../tests/firmware/fuzz_regressions/<t>/ and a fix in core/.

FUZZ_CXX     ?= clang++
FUZZ_SECONDS ?= 60
FUZZ_TIMEOUT ?= 5
FUZZ_JOBS_FLAGS ?=
FUZZ_LOGS    ?= $(wildcard ../logs/*.mcap)
FUZZ_PYTHON  ?= $(if $(wildcard ../.venv/bin/python),../.venv/bin/python,$(PYTHON))

FUZZ_TARGETS := v1 v2 command receive auth
FUZZ_BUILD   := $(BUILD)/fuzz
FUZZ_REGRESS := ../tests/firmware/fuzz_regressions
FUZZ_SEEDS   := fuzz/seeds
# the core as the AVR build has it, without the host API (ctypes) and the estimator (no target
# reaches it: the IMU samples come from the input)
FUZZ_CORE_SRC := $(filter-out core/host_api.cpp core/estimator.cpp,$(wildcard core/*.cpp))
FUZZ_FLAGS := -std=c++11 -g -O1 -fno-omit-frame-pointer -ffp-contract=off \
              -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
              -Wall -Wextra -Werror -Icore -Ifuzz
FUZZ_BINS := $(patsubst %,$(FUZZ_BUILD)/fuzz_%,$(FUZZ_TARGETS))

.PHONY: fuzz fuzz-build fuzz-regress fuzz-seeds

fuzz-build: $(FUZZ_BINS)

$(FUZZ_BUILD)/fuzz_%: fuzz/fuzz_%.cpp $(wildcard fuzz/*.h) $(FUZZ_CORE_SRC) $(CORE_HDR)
	@mkdir -p $(FUZZ_BUILD)
	@$(if $(V),:,echo '  FUZZCXX $@')
	$(Q)$(FUZZ_CXX) $(FUZZ_FLAGS) $< $(FUZZ_CORE_SRC) -o $@

fuzz: $(FUZZ_BINS)
	$(Q)for t in $(FUZZ_TARGETS); do \
	  mkdir -p $(FUZZ_BUILD)/corpus/$$t $(FUZZ_BUILD)/artifacts/$$t || exit 1; \
	  echo "== fuzz_$$t: $(FUZZ_SECONDS) s"; \
	  $(FUZZ_BUILD)/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) -timeout=$(FUZZ_TIMEOUT) \
	    -print_final_stats=1 -artifact_prefix=$(FUZZ_BUILD)/artifacts/$$t/ $(FUZZ_JOBS_FLAGS) \
	    $(FUZZ_BUILD)/corpus/$$t $$(ls -d $(FUZZ_SEEDS)/$$t $(FUZZ_REGRESS)/$$t 2>/dev/null) \
	    || { echo "fuzz_$$t: FINDING (see $(FUZZ_BUILD)/artifacts/$$t/)"; exit 1; }; \
	done

fuzz-regress: $(FUZZ_BINS)
	$(Q)for t in $(FUZZ_TARGETS); do \
	  dirs=$$(ls -d $(FUZZ_SEEDS)/$$t $(FUZZ_REGRESS)/$$t 2>/dev/null); \
	  [ -n "$$dirs" ] || continue; \
	  echo "== fuzz_$$t over $$dirs"; \
	  $(FUZZ_BUILD)/fuzz_$$t -runs=0 -timeout=$(FUZZ_TIMEOUT) $$dirs || exit 1; \
	done

# the raw seeds go to build/fuzz/raw-seeds; what is kept is libFuzzer's merge of them into
# fuzz/seeds (only files that add coverage, so the committed corpus stays small). Logs give
# no seeds for auth (its seeds are hand-made, README.md): skipped.
fuzz-seeds: $(FUZZ_BINS)
	$(Q)rm -rf $(FUZZ_BUILD)/raw-seeds
	$(FUZZ_PYTHON) fuzz/seed_corpus.py --out $(FUZZ_BUILD)/raw-seeds $(FUZZ_LOGS)
	$(Q)for t in $(FUZZ_TARGETS); do \
	  [ -d $(FUZZ_BUILD)/raw-seeds/$$t ] || continue; \
	  mkdir -p $(FUZZ_SEEDS)/$$t && \
	  $(FUZZ_BUILD)/fuzz_$$t -merge=1 $(FUZZ_SEEDS)/$$t $(FUZZ_BUILD)/raw-seeds/$$t 2>&1 | grep -E '^MERGE-OUTER: [0-9]+ new files' || exit 1; \
	done
