#!/usr/bin/env bash
# Runs the libFuzzer targets built by the fuzz preset (make fuzz; README "Fuzzing"). Each target
# first replays its regression inputs (tests/fuzz/regressions/<target>/), then fuzzes for
# FUZZ_SECONDS on a working copy of its seed corpus in build/fuzz/corpus/<target>/, so that the
# repository's corpus is never written. A crash, leak, timeout or sanitizer report fails the
# run; the input that caused it is kept in build/fuzz/artifacts/<target>/.
#
# Usage: tests/fuzz/run.sh [TARGET...]   (default: every target; FUZZ_SECONDS, default 60)
set -uo pipefail
cd "$(dirname "$0")/../.."

seconds=${FUZZ_SECONDS:-60}
build=build/fuzz
all=(config control flo mjpeg request)
targets=("${@:-${all[@]}}")

# Longest input per target: a config file, a control message (the daemon's default limit is
# far larger, but the parser's paths are all reached with short ones), a .flo of up to 512
# vectors, a small camera frame, a request head's fields.
declare -A max_len=([config]=8192 [control]=2048 [flo]=4108 [mjpeg]=16384 [request]=1024)
declare -A dict=([config]=tests/fuzz/config.dict [control]=tests/fuzz/control.dict
                 [request]=tests/fuzz/request.dict)

export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

failed=()
for t in "${targets[@]}"; do
    exe=$build/tests/fuzz/fuzz_$t
    if [ ! -x "$exe" ]; then
        echo "fuzz: $exe is not built (cmake --preset fuzz && cmake --build --preset fuzz)" >&2
        exit 2
    fi
    corpus=$build/corpus/$t
    artifacts=$build/artifacts/$t
    mkdir -p "$corpus" "$artifacts"
    cp -R "tests/fuzz/corpus/$t/." "$corpus/"

    regressions=(tests/fuzz/regressions/"$t"/*)
    if [ -e "${regressions[0]}" ]; then
        echo "fuzz: $t: replaying ${#regressions[@]} regression inputs"
        if ! "$exe" -timeout=10 "${regressions[@]}"; then
            failed+=("$t (regression)")
            continue
        fi
    fi

    options=(-max_total_time="$seconds" -max_len="${max_len[$t]:-4096}" -timeout=10
             -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$artifacts/")
    if [ -n "${dict[$t]:-}" ]; then options+=(-dict="${dict[$t]}"); fi
    echo "fuzz: $t: ${seconds} s on $corpus"
    start=$SECONDS
    if ! "$exe" "${options[@]}" "$corpus"; then
        failed+=("$t")
    fi
    echo "fuzz: $t: done in $((SECONDS - start)) s"
done

if [ ${#failed[@]} -gt 0 ]; then
    echo "fuzz: FAILED: ${failed[*]} (inputs in $build/artifacts/)" >&2
    exit 1
fi
echo "fuzz: all passed: ${targets[*]}"
