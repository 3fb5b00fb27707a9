#!/bin/sh
# SPDX-License-Identifier: MIT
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

repeats=${REPEATS:-3}
echo "bench-sweep: $scenario, $runs runs, metrics only ($(nproc) cores here); each study $repeats times, the fastest first"
for jobs in 1 2; do
    results=""
    for rep in $(seq "$repeats"); do
        rm -rf "$dir/j$jobs"
        start=$(now)
        "$omnisim" sweep "$scenario" --vary "sim.seed=1:$runs:$runs" -j "$jobs" --no-plots \
            -o "$dir/j$jobs" > "$dir/out-$jobs.txt"
        end=$(now)
        # "ran N in T s on J jobs (R runs/s)": the runs alone, after the points were checked
        inner=$(sed -n 's/.*(\([0-9]*\) runs\/s).*/\1/p' "$dir/out-$jobs.txt")
        results="$results $inner:$(awk -v s="$start" -v e="$end" 'BEGIN { print e - s }')"
    done
    echo "$results" | tr ' ' '\n' | grep . | sort -t: -k1,1nr | awk -F: -v j="$jobs" -v n="$runs" '
        NR == 1 { printf "  -j %d: %6.0f runs/s running (%6.0f runs/s per job); %6.0f runs/s end to end (%.2f s wall)\n",
                         j, $1, $1 / j, n / $2, $2 }
        { all = all sprintf(" %.0f", $1) }
        END { printf "        all studies, runs/s running:%s\n", all }'
done
cmp -s "$dir/j1/"*-sweep.csv "$dir/j2/"*-sweep.csv && echo "  -j 1 and -j 2 wrote the same CSV" || {
    echo "bench-sweep: -j 1 and -j 2 differ" >&2
    exit 1
}
