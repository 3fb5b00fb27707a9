#!/bin/sh
# SPDX-License-Identifier: MIT
# Makes (once) and names a virtual environment with python-can, cantools, the
# python canopen library, Lely's dcf-tools (dcfgen) and FMPy from PyPI, every
# package at the version tests/python/requirements.txt pins, for the tests that
# compare them with Debian's python3-can, drive the CiA 402 profile with a real
# CANopen master and the configuration dcfgen makes for ros2_canopen, and load
# the FMU as a Python user does.
#
#   tests/python/venv.sh ROOT     prints the venv's python on stdout
#
# The venv lives in ROOT/build/venv-can and is reused while it works and was
# made from the same requirements (a stamp holds their checksum).
# Exit 77 with "SKIP: reason" on stdout when it cannot be made (no python3-venv,
# PyPI unreachable).
set -u
root=${1:?usage: venv.sh ROOT}
here=$(cd "$(dirname "$0")" && pwd)
req="$here/requirements.txt"
venv="$root/build/venv-can"
py="$venv/bin/python"
stamp="$venv/.omnisim-ready"
want=$(sha256sum <"$req" | cut -c1-64)

ready() {
    [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] &&
        "$py" -c 'import can, cantools, canopen, dcfgen.cli, fmpy' >/dev/null 2>&1
}

if ready; then echo "$py"; exit 0; fi
mkdir -p "$root/build" || { echo "SKIP: cannot create $root/build"; exit 77; }
exec 9>"$root/build/.venv-can.lock"
flock -w 300 9 2>/dev/null || true
if ready; then echo "$py"; exit 0; fi

rm -rf "$venv"
if ! /usr/bin/python3 -m venv "$venv" >/dev/null 2>&1; then
    rm -rf "$venv"
    echo "SKIP: python3 -m venv failed (is python3-venv installed?)"
    exit 77
fi
if ! timeout 300 "$py" -m pip install --disable-pip-version-check -q --timeout 20 --retries 1 \
        -r "$req" >"$root/build/venv-can.log" 2>&1; then
    rm -rf "$venv"
    echo "SKIP: pip could not install tests/python/requirements.txt (PyPI unreachable?), see build/venv-can.log"
    exit 77
fi
# Everything installed must be what the file pins: nothing unpinned slipped in.
if ! "$py" -m pip freeze --disable-pip-version-check 2>/dev/null | LC_ALL=C sort >"$venv/.freeze" ||
        ! grep -E '^[A-Za-z0-9_.-]+==' "$req" | LC_ALL=C sort | cmp -s - "$venv/.freeze"; then
    echo "pip installed other versions than tests/python/requirements.txt pins:" >>"$root/build/venv-can.log"
    diff "$venv/.freeze" "$req" >>"$root/build/venv-can.log" 2>&1
    rm -rf "$venv"
    echo "FAIL: the venv differs from tests/python/requirements.txt (update the pins), see build/venv-can.log"
    exit 1
fi
echo "$want" >"$stamp"
echo "$py"
