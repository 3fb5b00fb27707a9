#!/bin/sh
# `make bench-sweep`: runs per second of `omnisim sweep` on a scenario (default
# scenarios/paper_fig5.ini) with metrics only (no per-run CSV, no plots), on one
# job and on two. The study varies sim.seed, which only moves the encoders'
# initial phases, so every run is the scenario itself.
# Target (docs/sweep.md): >= 1000 runs/s per core for paper_fig5, and
# near-linear scaling with jobs.
# Usage: bench/sweep.sh OMNISIM [SCENARIO.ini]   (RUNS=N sets the study size)
set -eu
omnisim=${1:?usage: bench/sweep.sh OMNISIM [SCENARIO.ini]}
scenario=${2:-scenarios/paper_fig5.ini}
runs=${RUNS:-2000}
dir=$(mktemp -d "${TMPDIR:-/tmp}/omnisim-bench-sweep-XXXXXX")
trap 'rm -rf "$dir"' EXIT

now() { date +%s.%N; }

echo "bench-sweep: $scenario, $runs runs, metrics only ($(nproc) cores here)"
for jobs in 1 2; do
    start=$(now)
    "$omnisim" sweep "$scenario" --vary "sim.seed=1:$runs:$runs" -j "$jobs" --no-plots \
        -o "$dir/j$jobs" > "$dir/out-$jobs.txt"
    end=$(now)
    # "ran N in T s on J jobs (R runs/s)": the runs alone, after the points were checked
    inner=$(sed -n 's/.*(\([0-9]*\) runs\/s).*/\1/p' "$dir/out-$jobs.txt")
    awk -v j="$jobs" -v n="$runs" -v s="$start" -v e="$end" -v r="$inner" 'BEGIN {
        w = e - s
        printf "  -j %d: %6.0f runs/s running (%6.0f runs/s per job); %6.0f runs/s end to end (%.2f s wall)\n",
               j, r, r / j, n / w, w
    }'
done
cmp -s "$dir/j1/"*-sweep.csv "$dir/j2/"*-sweep.csv && echo "  -j 1 and -j 2 wrote the same CSV" || {
    echo "bench-sweep: -j 1 and -j 2 differ" >&2
    exit 1
}
