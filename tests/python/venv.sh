#!/bin/sh
# SPDX-License-Identifier: MIT
# Makes (once) and names a virtual environment with a current python-can and
# cantools from PyPI, for the tests that compare them with Debian's python3-can.
#
#   tests/python/venv.sh ROOT     prints the venv's python on stdout
#
# The venv lives in ROOT/build/venv-can and is reused while it works.
# Exit 77 with "SKIP: reason" on stdout when it cannot be made (no python3-venv,
# PyPI unreachable).
set -u
root=${1:?usage: venv.sh ROOT}
venv="$root/build/venv-can"
py="$venv/bin/python"
stamp="$venv/.omnisim-ready"

ready() { [ -f "$stamp" ] && "$py" -c 'import can, cantools' >/dev/null 2>&1; }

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
        python-can cantools >"$root/build/venv-can.log" 2>&1; then
    rm -rf "$venv"
    echo "SKIP: pip could not install python-can and cantools (PyPI unreachable?), see build/venv-can.log"
    exit 77
fi
touch "$stamp"
echo "$py"
