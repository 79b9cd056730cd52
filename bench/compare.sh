#!/usr/bin/env bash
# bench/compare.sh BASE_BUILD NEW_BUILD [REPETITIONS]: the same benchmarks of two release builds
# (e.g. build/release of the previous commit in a git worktree, and of this tree), run
# alternately in one process tree — base, new, base, new, … — so both see the same machine, and
# the median time of each with the ratio new/base. A refactor should stay within noise (±3 %).
# VVR_BENCH_FILTER and ILLUSTRATION_BENCH_FILTER choose the benchmarks.
set -euo pipefail
base=${1:?base build folder}
new=${2:?new build folder}
reps=${3:-2}
filter=${VVR_BENCH_FILTER:-'flow/hs/384x288/real_time|flow/hs-pyramid/384x288/real_time|pipeline/|render/horseshoe/(volume|span|geometry)/800x600/real_time|render/brick-update|geometry/brick/1000/'}
ill_filter=${ILLUSTRATION_BENCH_FILTER:-'illustration/strokes/20|illustration/render/toon|illustration/render/hatching-50k'}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

for ((rep = 1; rep <= reps; rep++)); do
    for which in base new; do
        dir=$base
        [[ $which == new ]] && dir=$new
        "$dir/bench/vvr_bench" --benchmark_filter="$filter" --benchmark_min_time=0.5 \
            --benchmark_out="$out/vvr.$which.$rep.json" --benchmark_out_format=json >/dev/null
        "$dir/bench/illustration_bench" --benchmark_filter="$ill_filter" \
            --benchmark_out="$out/illustration.$which.$rep.json" --benchmark_out_format=json >/dev/null
    done
done

python3 - "$out" <<'PY'
import collections, glob, json, statistics, sys
times = collections.defaultdict(lambda: collections.defaultdict(list))
for path in glob.glob(sys.argv[1] + "/*.json"):
    which = path.rsplit("/", 1)[1].split(".")[1]
    for b in json.load(open(path))["benchmarks"]:
        times[b["name"]][which].append(b["real_time"])
print(f"{'benchmark':62s} {'base':>10s} {'new':>10s} {'new/base':>8s}")
for name in sorted(times):
    base, new = (statistics.median(times[name][w]) for w in ("base", "new"))
    print(f"{name:62s} {base:10.2f} {new:10.2f} {new / base:8.3f}")
PY
