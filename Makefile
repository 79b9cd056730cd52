# Thin wrapper over the scripts and CMake presets; see README.md.
.PHONY: all deps demo test asan tsan bench format clean

JOBS ?= $(shell nproc)
DEMO_INPUT ?= synthetic:left-box

all: deps
	cmake --preset dev
	cmake --build --preset dev -j $(JOBS)

deps:
	@bash scripts/install-deps.sh

# The main job: the pipeline over the built-in synthetic scene, with its brick summary, and the
# horseshoe of the scene's story (its first 18 s: the figure enters, leaves the box and goes).
demo: deps
	cmake --preset release
	cmake --build --preset release -j $(JOBS) --target vvr
	./build/release/apps/vvr/vvr process '$(DEMO_INPUT)' --out build/demo
	./build/release/apps/vvr/vvr render '$(DEMO_INPUT)' --to 450 --out build/demo/horseshoe.png
	./build/release/apps/vvr/vvr render '$(DEMO_INPUT)' --to 450 --layout box --out build/demo/box.png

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

bench: deps
	cmake --preset release -DVVR_BUILD_BENCH=ON
	cmake --build --preset release -j $(JOBS) --target vvr_bench vvr
	./build/release/bench/vvr_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true

format:
	git ls-files '*.cpp' '*.hpp' | xargs clang-format -i

clean:
	rm -rf build
