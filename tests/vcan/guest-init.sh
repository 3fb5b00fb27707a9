#!/bin/busybox sh
# SPDX-License-Identifier: MIT
# /init of the initramfs that tests/vcan/vm-run boots (busybox-static).
#
# Loads the modules listed in /lib/modules/load.list (dependencies first),
# brings up lo and vcan0, mounts the host's / (9p tag "host", read-only) at
# /host and the run's control folder (9p tag "ctl", read-write) at /ctl,
# then runs the command from /ctl/cmd in a chroot of /host and reports its
# exit status three ways: the line "vm-run: guest exit N" on the console,
# the file /ctl/status, and the isa-debug-exit port (qemu exits with
# (min(N,127) << 1) | 1). A guest-side failure reports "E" instead.
#
# Serial ports: ttyS0 console (kernel and this script), ttyS1 the command's
# stdout, ttyS2 its stderr (the command itself sees pipes).

/bin/busybox mkdir -p /proc /sys /dev /sbin /usr/bin /usr/sbin /host /ctl
/bin/busybox --install -s
export PATH=/bin:/sbin:/usr/bin:/usr/sbin

mount -t devtmpfs devtmpfs /dev 2>/dev/null
exec </dev/console >/dev/console 2>&1
mount -t proc proc /proc
mount -t sysfs sysfs /sys

CTL_OK=0

debug_exit() {
    # One byte to port 0xf4 (isa-debug-exit); qemu exits at once.
    # shellcheck disable=SC2059 # the format is the byte, as an octal escape
    printf "\\$(printf %03o "$1")" | dd of=/dev/port bs=1 seek=244 count=1 2>/dev/null
    sync
    poweroff -f
}

report() {
    st=$1
    echo "vm-run: guest exit $st"
    if [ "$CTL_OK" = 1 ]; then
        echo "$st" >/ctl/status
    fi
    sync
    if [ "$st" -gt 127 ]; then
        debug_exit 127
    fi
    debug_exit "$st"
}

fail() {
    echo "vm-run: guest error: $*"
    if [ "$CTL_OK" = 1 ]; then
        echo E >/ctl/status
        echo "$*" >/ctl/error
    fi
    sync
    debug_exit 127
}

# Modules, in the order vm-run resolved from modules.dep.
while read -r mod; do
    [ -n "$mod" ] || continue
    insmod "/lib/modules/$mod" || fail "insmod $mod failed"
done </lib/modules/load.list

P9="trans=virtio,version=9p2000.L,msize=262144"
mount -t 9p -o "$P9" ctl /ctl || fail "cannot mount the control share"
CTL_OK=1
[ -r /ctl/config ] || fail "no /ctl/config"
# shellcheck disable=SC1091 # written by vm-run
. /ctl/config

ip link set lo up || fail "cannot bring up lo"
ip link add dev vcan0 type vcan || fail "cannot create vcan0"
ip link set up vcan0 || fail "cannot bring up vcan0"

R=/host
mount -t 9p -o "$P9,ro,cache=loose" host "$R" || fail "cannot mount the host's / (9p)"
mount -t tmpfs -o mode=1777 tmpfs "$R/tmp" || fail "cannot mount /tmp"
mount -t devtmpfs devtmpfs "$R/dev" || fail "cannot mount /dev"
mkdir -p "$R/dev/pts" "$R/dev/shm"
mount -t devpts -o newinstance,ptmxmode=0666 devpts "$R/dev/pts" || fail "cannot mount /dev/pts"
mount -t tmpfs -o mode=1777 tmpfs "$R/dev/shm" || fail "cannot mount /dev/shm"
mount -t proc proc "$R/proc" || fail "cannot mount /proc"
mount -t sysfs sysfs "$R/sys" || fail "cannot mount /sys"
mount -t tmpfs -o mode=0755 tmpfs "$R/run" || fail "cannot mount /run"

i=0
while [ "$i" -lt "${VM_NSHARES:-0}" ]; do
    dir=""
    eval "dir=\$VM_SHARE_$i"
    mkdir -p "$R$dir" || fail "cannot create mount point $dir"
    mount -t 9p -o "$P9" "share$i" "$R$dir" || fail "cannot mount share $dir"
    i=$((i + 1))
done

[ -d "$R$VM_CWD" ] || fail "working directory $VM_CWD does not exist in the guest (under /tmp? pass it with --share)"
[ -x "$R/bin/sh" ] || fail "no /bin/sh in the host's /"

# Raw mode: no newline translation on the command's output.
stty -F /dev/ttyS1 raw -echo || fail "cannot set up ttyS1"
stty -F /dev/ttyS2 raw -echo || fail "cannot set up ttyS2"

# The command script goes to the chroot's /run (a tmpfs); /ctl stays out of
# the command's reach.
mkdir -p "$R/run/vm-run" || fail "cannot create /run/vm-run"
cp /ctl/cmd "$R/run/vm-run/cmd" || fail "no /ctl/cmd"

# The command writes to pipes, as under a test harness on the host (no tty:
# no colours, no line discipline); two cats copy them to the serial ports.
mkfifo /out.fifo /err.fifo || fail "cannot create fifos"
cat </out.fifo >/dev/ttyS1 &
out_pid=$!
cat </err.fifo >/dev/ttyS2 &
err_pid=$!
chroot "$R" /bin/sh /run/vm-run/cmd </dev/null >/out.fifo 2>/err.fifo
st=$?

# Background processes the command left behind may hold the pipes open:
# give the copies two seconds to reach end of file.
( sleep 2; kill "$out_pid" "$err_pid" 2>/dev/null ) &
guard=$!
wait "$out_pid" "$err_pid"
kill "$guard" 2>/dev/null

# stty sets the mode with TCSADRAIN: waits until the output has left.
stty -F /dev/ttyS1 raw
stty -F /dev/ttyS2 raw
report "$st"
