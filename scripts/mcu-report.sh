#!/bin/sh
# SPDX-License-Identifier: MIT
# Reports one Cortex-M image for `make mcu`: the library's text/data/bss (its
# writable data must be zero), the worst-case stack of omni_step's call tree,
# and the instructions per step counted under qemu (docs/mcu.md).
# usage: mcu-report.sh DIR LABEL ROOT NUM QEMU-MACHINE-ARGS...
# (NUM fixed: the step's call tree must be integer only)
# With TEXT_BUDGET and STACK_BUDGET in the environment (bytes), the library's
# text and the step's stack bound must be within them (the real-time profile's
# targets, docs/mcu.md); STACK_ROOTS names the other entry points a firmware
# steps the plant with, each bounded and held to STACK_BUDGET too.
set -eu
dir=$1 label=$2 root=$3 num=$4
shift 4
only=
[ "$num" = fixed ] && only=--integer-only
echo "== $label"
arm-none-eabi-size -t "$dir/libomnisim.a" | tail -n 1 | {
    read -r text data bss _
    echo "  library: text $text B, data $data B, bss $bss B"
    if [ "$data" != 0 ] || [ "$bss" != 0 ]; then
        echo "  FAIL: the library has writable data" >&2
        exit 1
    fi
    if [ -n "${TEXT_BUDGET:-}" ] && [ "$text" -gt "$TEXT_BUDGET" ]; then
        echo "  FAIL: the library's text is above its budget of $TEXT_BUDGET B" >&2
        exit 1
    fi
}
python3 scripts/stack-usage.py $only arm-none-eabi-objdump "$dir/fig5.elf" "$root" "$dir"/lib/*.ci > "$dir/stack.txt" ||
    { sed 's/^/  /' "$dir/stack.txt"; exit 1; }
sed 's/^/  /' "$dir/stack.txt"
for other in ${STACK_ROOTS:-}; do
    python3 scripts/stack-usage.py $only arm-none-eabi-objdump "$dir/fig5.elf" "$other" "$dir"/lib/*.ci \
        > "$dir/stack-$other.txt" || { sed 's/^/  /' "$dir/stack-$other.txt"; exit 1; }
    sed -n 's/^\(worst-case stack of .*\)$/  \1/p' "$dir/stack-$other.txt"
done
if [ -n "${STACK_BUDGET:-}" ]; then
    for file in "$dir/stack.txt" ${STACK_ROOTS:+$(for other in $STACK_ROOTS; do echo "$dir/stack-$other.txt"; done)}; do
        bound=$(sed -n 's/^worst-case stack of [^:]*: \([0-9]*\) bytes$/\1/p' "$file")
        if [ -z "$bound" ] || [ "$bound" -gt "$STACK_BUDGET" ]; then
            echo "  FAIL: $(head -n 1 "$file"), above the budget of $STACK_BUDGET B" >&2
            exit 1
        fi
    done
fi
qemu-system-arm -nographic -monitor none -serial none -semihosting-config enable=on,target=native \
    -icount shift=0 "$@" -kernel "$dir/fig5.elf" 2> "$dir/fig5.out"
awk '/^STEPS/ { printf "  instructions per step (paper_fig5, qemu -icount): mean %d, largest %d over %d steps\n", $3, $4, $2
               printf "  after the first step: largest %d; steps above 40 000: %d\n", $5, $6 }
     /^STACK/ { printf "  stack used by the whole test firmware, measured: %d B\n", $2 }
     /^OPS/ { printf "  instructions per operation: omni_real * %.1f, / %.1f, atan %.1f, sin %.1f;", $2 / 10, $3 / 10, $4 / 10, $5 / 10
              printf " fixed.h mul %.1f, div %.1f, atan2 %.1f, sincos %.1f\n", $6 / 10, $7 / 10, $8 / 10, $9 / 10 }' "$dir/fig5.out"
grep -qx PASS "$dir/fig5.out"
