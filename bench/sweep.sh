#!/bin/sh
# SPDX-License-Identifier: MIT
# `make bench-sweep`: runs per second of `omnisim sweep` on a scenario (default
# scenarios/paper_fig5.ini) with metrics only (no per-run CSV, no plots), on one
# job and on two. The study varies sim.seed, which only moves the encoders'
# initial phases, so every run is the scenario itself.
# Target (docs/sweep.md): >= 1000 runs/s per core for paper_fig5, and
# near-linear scaling with jobs. Then the yardstick (YARDSTICK=path of
# omnisim-rk4-yardstick, bench/rk4_yardstick.c): a one-job sweep of 400 runs
# against a bare fixed-step RK4 loop over the same equations doing the same
# 400 runs, in pairs, the sweep's wall time over the loop's (target <= 0.5).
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

if [ -n "${YARDSTICK:-}" ]; then
    pairs=${PAIRS:-5}
    echo "bench-sweep: against the RK4 yardstick, 400 runs of $scenario on one job, $pairs pairs (sweep, loop)"
    ratios=""
    for pair in $(seq "$pairs"); do
        rm -rf "$dir/y"
        start=$(now)
        "$omnisim" sweep "$scenario" --vary "sim.seed=1:400:400" -j 1 --no-plots -o "$dir/y" > /dev/null
        mid=$(now)
        "$YARDSTICK" "$scenario" 400 > "$dir/yardstick.txt"
        end=$(now)
        ratios="$ratios $(awk -v s="$start" -v m="$mid" -v e="$end" 'BEGIN { printf "%.4f:%.4f:%.4f", (m - s) / (e - m), m - s, e - m }')"
    done
    echo "$ratios" | tr ' ' '\n' | grep . | sort -t: -k1,1n | awk -F: '
        { r[NR] = $1; line = line sprintf(" %.3f", $1); sw[NR] = $2; ys[NR] = $3 }
        END { m = int((NR + 1) / 2)
              printf "  sweep / yardstick: median %.3f (pairs:%s); that pair: sweep %.3f s, loop %.3f s (target <= 0.5)\n",
                     r[m], line, sw[m], ys[m] }'
    sed -n 's/^final: /  the loop'"'"'s final state: /p' "$dir/yardstick.txt"
fi
