#!/bin/sh
# SPDX-License-Identifier: MIT
# The Debian packages as a user gets them: installed with dpkg into a scratch
# root, `omnisim run` on an installed scenario, the README's harness example
# built against the installed pkg-config file, then both packages removed and
# nothing of theirs left behind.
# usage: deb-test.sh DEB_DIR VERSION
set -eu
debs=$1
version=$2
root=$(mktemp -d "${TMPDIR:-/tmp}/omnisim-deb.XXXXXX")
trap 'rm -rf "$root"' EXIT
arch=$(dpkg --print-architecture)
multiarch=$(dpkg-architecture -qDEB_HOST_MULTIARCH)
pass() { echo "PASS: $*"; }
fail() { echo "FAIL: $*" >&2; exit 1; }

# A dpkg database of its own. The libraries the packages depend on are the
# host's (the scratch root is no system), hence --force-depends.
mkdir -p "$root/var/lib/dpkg/info" "$root/var/lib/dpkg/updates" "$root/var/lib/dpkg/triggers"
touch "$root/var/lib/dpkg/status"
dpkg_root() {
    dpkg --root="$root" --force-not-root --force-depends --force-script-chrootless \
         --log=/dev/null "$@"
}
dpkg_root -i "$debs/omnisim_${version}_${arch}.deb" "$debs/libomnisim-dev_${version}_${arch}.deb" \
    > "$root/dpkg-install.txt" 2>&1 || { cat "$root/dpkg-install.txt" >&2; fail "dpkg -i"; }
dpkg_root -s omnisim libomnisim-dev | grep -q "^Version: $version$" || fail "dpkg -s: not version $version"
pass "dpkg installed omnisim and libomnisim-dev $version"

for f in usr/bin/omnisim usr/share/omnisim/scenarios/paper_fig5.ini usr/share/omnisim/scenarios/carpet_drive-log.csv usr/share/omnisim/omnisim.dbc \
         usr/share/omnisim/omnisim.eds usr/share/omnisim/omnisim.fmu \
         usr/share/man/man1/omnisim.1.gz usr/share/bash-completion/completions/omnisim \
         usr/share/doc/omnisim/copyright usr/include/omnisim/omnisim.h \
         "usr/lib/$multiarch/libomnisim.a" "usr/lib/$multiarch/pkgconfig/omnisim.pc"; do
    [ -f "$root/$f" ] || fail "not installed: /$f"
done
pass "every file in place"

cli="$root/usr/bin/omnisim"
"$cli" --version | grep -q "^omnisim $version " || fail "omnisim --version is not $version"
"$cli" run "$root/usr/share/omnisim/scenarios/paper_fig5.ini" -o "$root/out" > "$root/run.txt" 2>&1 ||
    { cat "$root/run.txt" >&2; fail "omnisim run on the installed paper_fig5.ini"; }
rows=$(wc -l < "$root/out/paper_fig5.csv")
[ "$rows" -eq 3002 ] || fail "paper_fig5.csv has $rows lines, not 3002"
vx=$(tail -1 "$root/out/paper_fig5.csv" | cut -d, -f5)
awk -v vx="$vx" 'BEGIN { exit !(vx > 1.98 && vx < 2.02) }' || fail "final vx $vx, not 2 m/s"
pass "omnisim run on the installed scenario: 3001 rows, final vx $vx"

"$cli" fit "$root/usr/share/omnisim/scenarios/carpet_drive.ini" \
    --data "$root/usr/share/omnisim/scenarios/carpet_drive-log.csv" --free friction.mu_max,wheel.2.normal \
    --no-plots -o "$root/fit" > "$root/fit.txt" 2>&1 || { cat "$root/fit.txt" >&2; fail "omnisim fit on the installed example"; }
[ "$(wc -l < "$root/fit/carpet_drive-fit.csv")" -eq 3 ] || fail "carpet_drive-fit.csv is not a header and 2 rows"
pass "omnisim fit on the installed example log"

# The README's harness example, with a one-line proportional "firmware".
src=$(dirname "$0")/../..
{
    printf '#include <stdint.h>\n#include <omnisim/omnisim.h>\nstatic uint16_t last;\n'
    printf 'static double my_firmware_step(uint16_t count, double current)\n'
    printf '{ int16_t delta = (int16_t)(count - last); last = count; (void)current;\n'
    printf '  return 0.1 * (100.0 - delta * 6.2831853 / (2000 * 1e-3)); }\n'
    sed -n '/^## Linking the library into a test harness/,/^## /p' "$src/README.md" |
        sed -n '/^```c$/,/^```$/p' | sed '1d;$d'
} > "$root/harness.c"
pc="PKG_CONFIG_LIBDIR=$root/usr/lib/$multiarch/pkgconfig PKG_CONFIG_SYSROOT_DIR=$root"
flags=$(env $pc pkg-config --cflags --libs omnisim) || fail "pkg-config does not find omnisim"
cc -std=c99 -Wall -Wextra -Werror "$root/harness.c" $flags -lm -o "$root/harness" > "$root/cc.txt" 2>&1 ||
    { cat "$root/cc.txt" >&2; fail "the README's harness does not build against the installed .pc"; }
"$root/harness" || fail "the README's harness failed"
pass "the README's harness built with pkg-config against libomnisim-dev and ran"

dpkg_root --purge omnisim libomnisim-dev > "$root/dpkg-remove.txt" 2>&1 ||
    { cat "$root/dpkg-remove.txt" >&2; fail "dpkg --purge"; }
left=$(cd "$root" && find usr -mindepth 1 2>/dev/null | head -5)
[ -z "$left" ] || fail "left behind after --purge: $left"
pass "dpkg --purge left nothing behind"
