# Thin wrapper over the scripts and CMake presets; see README.md.
.PHONY: all deps demo test asan tsan fuzz fuzz-ci bench format clean

JOBS ?= $(shell nproc)
FUZZ_SECONDS ?= 60
DEMO_INPUT ?= synthetic:left-box

all: deps
	cmake --preset dev
	cmake --build --preset dev -j $(JOBS)

deps:
	@bash scripts/install-deps.sh

# The main job: the daemon on the built-in synthetic scenes, looping at real time, with the wall
# of all of them on http://127.0.0.1:8080/ (Ctrl-C stops it; a tile opens its scene's viewer). First,
# the offline tool renders the scene's story (its first 18 s: the figure enters, leaves the box
# and goes) as two pictures, and the left-bag scene (a bag left, a suitcase taken) as a third.
demo: deps
	cmake --preset release
	cmake --build --preset release -j $(JOBS) --target vvr vvrd
	./build/release/apps/vvr/vvr render '$(DEMO_INPUT)' --to 450 --out build/demo/horseshoe.png
	./build/release/apps/vvr/vvr render '$(DEMO_INPUT)' --to 450 --layout box --out build/demo/box.png
	./build/release/apps/vvr/vvr render synthetic:left-bag --to 1025 --out build/demo/left-bag.png
	@echo "vvrd: open the viewer at the URL below (Ctrl-C stops the daemon)"
	./build/release/apps/vvrd/vvrd --source 'left-box=$(DEMO_INPUT)' --source fall=synthetic:fall \
		--source left-bag=synthetic:left-bag --source crowd-start=synthetic:crowd-start \
		--source lights=synthetic:lights

test: deps
	cmake --preset dev
	cmake --build --preset dev -j $(JOBS)
	ctest --preset dev

asan: deps
	cmake --preset asan
	cmake --build --preset asan -j $(JOBS)
	ctest --preset asan

tsan: deps
	cmake --preset tsan
	cmake --build --preset tsan -j $(JOBS)
	ctest --preset tsan

# libFuzzer targets (clang, ASan + UBSan; README "Fuzzing"): each replays its regression inputs,
# then fuzzes for FUZZ_SECONDS on a copy of its seed corpus in build/fuzz/corpus/; a crash, leak
# or sanitizer report fails, its input kept in build/fuzz/artifacts/.
fuzz: deps
	cmake --preset fuzz
	cmake --build --preset fuzz -j $(JOBS)
	FUZZ_SECONDS=$(FUZZ_SECONDS) bash tests/fuzz/run.sh

# The short run CI makes (.ci/run).
fuzz-ci:
	$(MAKE) fuzz FUZZ_SECONDS=20

bench: deps
	cmake --preset release -DVVR_BUILD_BENCH=ON
	cmake --build --preset release -j $(JOBS) --target vvr_bench vvrd_bench vvrd_capacity capture_bench illustration_bench vvr vvrd
	./build/release/bench/vvr_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
	./build/release/bench/capture_bench
	./build/release/bench/illustration_bench
	./build/release/bench/vvrd_bench ./build/release/apps/vvrd/vvrd
	./build/release/bench/vvrd_capacity ./build/release/apps/vvrd/vvrd

format:
	git ls-files '*.cpp' '*.hpp' | xargs clang-format -i

clean:
	rm -rf build
