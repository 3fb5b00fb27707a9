#!/bin/sh
# SPDX-License-Identifier: MIT
# Installs the Debian 12 packages omnisim needs to build, run and test.
# Installs only what is missing; safe to run repeatedly. Needs root (or sudo).
set -eu

packages="build-essential pkg-config check clang libclang-rt-14-dev man-db bash-completion debhelper dpkg-dev fakeroot lintian libinih-dev libcminpack-dev libmicrohttpd-dev chromium gnuplot-nox libosmesa6-dev libpng-dev libfreetype-dev fonts-dejavu-core locales qemu-system-x86 busybox-static can-utils cpio python3 python3-can python3-canmatrix python3-venv parallel gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm devscripts"

missing=""
for p in $packages; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done

[ -z "$missing" ] && exit 0

if [ "$(id -u)" -eq 0 ]; then sudo=""; else sudo="sudo"; fi
echo "install-deps: installing:$missing" >&2
$sudo apt-get update -qq
# shellcheck disable=SC2086
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $missing >&2
