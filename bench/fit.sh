#!/bin/sh
# SPDX-License-Identifier: MIT
# `make bench-fit`: the wall time of `omnisim fit` with default settings on the README's
# example, a 4-second log (scenarios/carpet_drive-log.csv) and three free parameters
# (friction.k given its true value, 150), on one job and on two, with the number of
# simulations it ran; each fit REPEATS times, the fastest counts. Target (docs/fit.md): under
# 0.5 s on one core.
# Usage: bench/fit.sh OMNISIM
set -eu
omnisim=${1:?usage: bench/fit.sh OMNISIM}
free=${FREE:-friction.mu_max,wheel.2.normal,motor.resistance}
repeats=${REPEATS:-5}
dir=$(mktemp -d "${TMPDIR:-/tmp}/omnisim-bench-fit-XXXXXX")
trap 'rm -rf "$dir"' EXIT

now() { date +%s.%N; }

echo "bench-fit: scenarios/carpet_drive.ini to scenarios/carpet_drive-log.csv, --free $free ($(nproc) cores here)"
for jobs in 1 2; do
    best=""
    for rep in $(seq "$repeats"); do
        start=$(now)
        "$omnisim" fit scenarios/carpet_drive.ini --data scenarios/carpet_drive-log.csv --set friction.k=150 --free "$free" -j "$jobs" \
            --no-plots -o "$dir/j$jobs" > "$dir/out-$jobs.txt"
        end=$(now)
        best=$(awk -v s="$start" -v e="$end" -v b="$best" 'BEGIN { t = e - s; print (b == "" || t < b) ? t : b }')
    done
    sims=$(sed -n 's/.*parameters, \([0-9]*\) simulations.*/\1/p' "$dir/out-$jobs.txt")
    echo "$best" > "$dir/wall-$jobs"
    printf '  -j %d: %.3f s wall (fastest of %d), %s simulations (%.2f ms each, the fit'"'"'s own work included)\n' \
        "$jobs" "$best" "$repeats" "$sims" "$(awk -v t="$best" -v n="$sims" 'BEGIN { print 1000 * t / n }')"
done
awk -v a="$(cat "$dir/wall-1")" -v b="$(cat "$dir/wall-2")" 'BEGIN { printf "  -j 2 takes %.2f of -j 1'"'"'s time\n", b / a }'
cmp -s "$dir/j1/carpet_drive-fit.csv" "$dir/j2/carpet_drive-fit.csv" && echo "  -j 1 and -j 2 found the same values" || {
    echo "bench-fit: -j 1 and -j 2 differ" >&2
    exit 1
}
awk -v a="$(cat "$dir/wall-1")" 'BEGIN { if (a >= 0.5) { print "  target missed: 0.5 s on one job"; exit 0 }
                                          print "  target met: under 0.5 s on one job" }'
