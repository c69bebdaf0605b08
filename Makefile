# The two commands of the README. Both install missing Debian packages first.
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: run test deps build test-asan fuzz soak clean format tidy

deps:
	@if [ "$$(id -u)" -eq 0 ]; then scripts/install-deps; else sudo scripts/install-deps; fi

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo $(CMAKE_FLAGS)

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

run: build
	$(BUILD)/bin/tissueguard console

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

test-asan: deps
	cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DTG_SANITIZE=ON $(CMAKE_FLAGS)
	cmake --build build-asan -j $(JOBS)
	cd build-asan && LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp ctest --output-on-failure -j $(JOBS) -LE torch

# libFuzzer on the file parsers (clang-14): FUZZ_SECONDS per target, seeds in tests/fuzz/corpus,
# new inputs and crashes under build-fuzz/ (docs/reliability.md).
FUZZ_SECONDS ?= 600
FUZZ_TARGETS ?= config scenario headless_script cloud_file model_file replay_record
fuzz:
	@if [ "$$(id -u)" -eq 0 ]; then scripts/install-deps --fuzz; else sudo scripts/install-deps --fuzz; fi
	CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTG_FUZZ=ON $(CMAKE_FLAGS)
	cmake --build build-fuzz --target tg_fuzz_all -j $(JOBS)
	@for t in $(FUZZ_TARGETS); do \
	  mkdir -p build-fuzz/corpus/$$t build-fuzz/artifacts/$$t; \
	  echo "fuzz_$$t: $(FUZZ_SECONDS) s"; \
	  build-fuzz/fuzz/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) -timeout=10 -rss_limit_mb=2048 \
	    -artifact_prefix=build-fuzz/artifacts/$$t/ -print_final_stats=1 \
	    build-fuzz/corpus/$$t tests/fuzz/corpus/$$t || exit 1; \
	done

# Back-to-back simulated episodes with RSS sampling (SOAK_EPISODES, SOAK_CONFIG).
SOAK_EPISODES ?= 1000
SOAK_CONFIG ?= config/default.yaml
SOAK_MAX_STEPS ?= 3
soak: build
	rm -rf $(BUILD)/soak
	$(BUILD)/bin/tissueguard soak --episodes $(SOAK_EPISODES) --config $(SOAK_CONFIG) --max-steps $(SOAK_MAX_STEPS) --out $(BUILD)/soak

format:
	clang-format -i $$(git ls-files '*.cpp' '*.h')

tidy:
	clang-tidy -p $(BUILD) $$(git ls-files 'core/*.cpp' 'app/*.cpp')

clean:
	rm -rf $(BUILD) build-asan build-fuzz
