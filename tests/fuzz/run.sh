#!/bin/sh
# SPDX-License-Identifier: MIT
# Runs the fuzz harnesses built in build-fuzz/fuzz/ (make fuzz, make test-fuzz).
#   run.sh replay 0 NAME...   every file of tests/fuzz/corpus/NAME/ and
#                             tests/fuzz/crashes/NAME/ once, as regression inputs
#   run.sh fuzz SECONDS NAME...  fuzz each for SECONDS from its corpus; new inputs go to
#                             build-fuzz/corpus/NAME/, a crash to build-fuzz/crashes/NAME/
#   run.sh merge 0 NAME...    adds to tests/fuzz/corpus/NAME/ the inputs of build-fuzz/corpus/NAME/
#                             that reach code it does not (libFuzzer's -merge=1)
# Prints one line per harness: executions and executions per second. Exits 1 on
# the first harness that fails, with the end of its log.
set -u
mode=$1
seconds=$2
shift 2
bin=build-fuzz/fuzz
src=tests/fuzz
mkdir -p build-fuzz/logs
# libFuzzer's options for every mode: no input slower than 10 s, a crash's
# input kept where its mode says, and the counters at the end.
common="-timeout=10 -rss_limit_mb=2048 -print_final_stats=1"
status=0
for name in "$@"; do
    log=build-fuzz/logs/$name.$mode.log
    mkdir -p "build-fuzz/crashes/$name" "build-fuzz/corpus/$name"
    dirs="$src/corpus/$name"
    [ -d "$src/crashes/$name" ] && dirs="$dirs $src/crashes/$name"
    start=$(date +%s)
    case $mode in
    replay)
        # the files alone: each input run once, no mutation
        # shellcheck disable=SC2086
        files=$(find $dirs -type f | sort)
        # shellcheck disable=SC2086
        "$bin/$name" $common -artifact_prefix="build-fuzz/crashes/$name/" $files > "$log" 2>&1
        rc=$?
        count=$(echo "$files" | grep -c .)
        ;;
    fuzz)
        # shellcheck disable=SC2086
        "$bin/$name" $common -max_total_time="$seconds" -artifact_prefix="build-fuzz/crashes/$name/" \
            "build-fuzz/corpus/$name" $dirs > "$log" 2>&1
        rc=$?
        ;;
    merge)
        # the corpus here is kept whole (the seeds by their names); of the new
        # inputs only those that reach something it does not are added
        rm -rf "build-fuzz/merged/$name"
        mkdir -p build-fuzz/merged
        cp -R "$src/corpus/$name" "build-fuzz/merged/$name"
        "$bin/$name" $common -merge=1 "build-fuzz/merged/$name" "build-fuzz/corpus/$name" > "$log" 2>&1
        rc=$?
        if [ $rc -eq 0 ]; then
            rm -rf "$src/corpus/$name"
            mv "build-fuzz/merged/$name" "$src/corpus/$name"
        fi
        ;;
    *)
        echo "run.sh: unknown mode $mode" >&2
        exit 2
        ;;
    esac
    elapsed=$(( $(date +%s) - start ))
    if [ "$mode" = replay ]; then
        runs=$count # each file once; too few for a rate
    else
        runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    fi
    [ -n "$runs" ] || runs=0
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    [ -n "$rate" ] || rate=$(( runs / (elapsed > 0 ? elapsed : 1) ))
    [ "$mode" = replay ] && rate=-
    corpus=$(find "$src/corpus/$name" -type f | wc -l)
    if [ $rc -ne 0 ]; then
        echo "fuzz $mode $name: FAILED (exit $rc) after $runs executions; log $log:" >&2
        grep -E 'ERROR|SUMMARY|runtime error|Test unit written|ABORT|DEADLY|timeout' "$log" | head -20 >&2
        tail -30 "$log" >&2
        echo "fuzz: keep the input as a regression: copy it to $src/crashes/$name/ once fixed" >&2
        status=1
        break
    fi
    printf '%-6s %-14s %10s executions %8s exec/s %4ss  corpus %s files\n' \
        "$mode" "$name" "$runs" "$rate" "$elapsed" "$corpus"
done
exit $status
