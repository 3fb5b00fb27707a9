#!/bin/sh
# SPDX-License-Identifier: MIT
# `make bench-view`: what the live view costs the simulation. `omnisim serve --http` in the
# realtime clock for SECONDS (default 10) three times each with no browser and with 4 headless
# Chromium browsers on the live page (each drawing the field and the charts as it gets samples),
# alternating; the tick lateness p99 of each run from serve's summary, and the median of each.
# Target (docs/view.md): with 4 browsers within 10 % of none.
# Usage: bench/view.sh OMNISIM
set -eu
omnisim=${1:?usage: bench/view.sh OMNISIM}
seconds=${SECONDS_EACH:-10}
repeats=${REPEATS:-3}
dir=$(mktemp -d "${TMPDIR:-/tmp}/omnisim-bench-view-XXXXXX")
browsers=""
cleanup() {
    for pid in $browsers; do kill "$pid" 2>/dev/null || true; done
    rm -rf "$dir"
}
trap cleanup EXIT
command -v chromium > /dev/null || { echo "bench-view: no chromium on PATH: not measured"; exit 0; }

# One run: serve for $seconds with $1 browsers; prints its late_p99_us and the samples sent.
run() {
    n=$1
    "$omnisim" serve scenarios/paper_fig5.ini --tcp 127.0.0.1:0 --http 127.0.0.1:0 --duration "$seconds" \
        2> "$dir/serve.err" &
    serve=$!
    port=""
    while [ -z "$port" ]; do
        sleep 0.05
        port=$(sed -n 's|.*live view on http://127.0.0.1:\([0-9]*\)/.*|\1|p' "$dir/serve.err")
    done
    browsers=""
    i=0
    while [ "$i" -lt "$n" ]; do
        chromium --headless=new --no-sandbox --disable-gpu --user-data-dir="$dir/profile$i" \
            --window-size=1520,720 "http://127.0.0.1:$port/" > /dev/null 2>&1 &
        browsers="$browsers $!"
        i=$((i + 1))
    done
    wait "$serve"
    for pid in $browsers; do kill "$pid" 2>/dev/null || true; done
    for pid in $browsers; do wait "$pid" 2>/dev/null || true; done
    browsers=""
    p99=$(sed -n 's/.*late_p99_us=\([0-9.]*\).*/\1/p' "$dir/serve.err")
    viewers=$(sed -n 's/.*http requests=[0-9]* viewers=\([0-9]*\).*samples_sent=\([0-9]*\).*/\1 \2/p' "$dir/serve.err")
    echo "$p99 $viewers"
}

echo "bench-view: serve paper_fig5 --http, realtime, ${seconds} s a run, $repeats runs each, alternating ($(nproc) cores here)"
: > "$dir/none"
: > "$dir/four"
for rep in $(seq "$repeats"); do
    r0=$(run 0)
    r4=$(run 4)
    echo "  run $rep: no browser p99 ${r0%% *} us; 4 browsers p99 ${r4%% *} us (viewers and samples sent: ${r4#* })"
    echo "${r0%% *}" >> "$dir/none"
    echo "${r4%% *}" >> "$dir/four"
done
median() { sort -n "$1" | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
a=$(median "$dir/none")
b=$(median "$dir/four")
awk -v a="$a" -v b="$b" 'BEGIN {
    printf "  tick lateness p99, median of the runs: %.0f us without a browser, %.0f us with 4: ratio %.2f\n", a, b, b / a
    if (b <= 1.1 * a) print "  target met: within 10 %"; else print "  target missed: more than 10 % above"
}'
