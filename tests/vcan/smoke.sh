#!/bin/sh
# SPDX-License-Identifier: MIT
# Smoke test of the SocketCAN VM: vcan0 exists, can-utils and python-can
# send and receive on it. Runs inside the VM; started on the host it
# re-runs itself through tests/vcan/vm-run (exit 77 with SKIP: if the VM
# cannot run here).
#
#   tests/vcan/smoke.sh
#   tests/vcan/vm-run -- tests/vcan/smoke.sh
set -u

if [ "${OMNISIM_VCAN_VM:-}" != 1 ]; then
    exec "$(dirname "$0")/vm-run" -- "$0" "$@"
fi

fails=0
pass() { echo "PASS: $*"; }
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }

# 1. vcan0 is there, up, and a CAN device (ARPHRD_CAN = 280).
if [ -d /sys/class/net/vcan0 ] && [ "$(cat /sys/class/net/vcan0/type)" = 280 ] &&
    [ $(($(cat /sys/class/net/vcan0/flags) & 1)) -eq 1 ]; then
    pass "vcan0 exists and is up"
else
    fail "vcan0 missing or down"
fi

# 2. cansend -> candump. Send only once candump's socket is bound (its
# receiver shows in /proc/net/can/rcvlist_all), so no frame is lost.
tmp=$(mktemp -d)
timeout 10 candump -n 1 vcan0 >"$tmp/dump" 2>"$tmp/dump.err" &
dump_pid=$!
i=0
while [ $i -lt 100 ] && ! grep -q 'vcan0' /proc/net/can/rcvlist_all 2>/dev/null; do
    sleep 0.05
    i=$((i + 1))
done
if cansend vcan0 123#DEADBEEF; then
    if wait "$dump_pid" && grep -Eq 'vcan0 +123 +\[4\] +DE AD BE EF' "$tmp/dump"; then
        pass "candump saw cansend's frame: $(sed 's/^ *//' "$tmp/dump")"
    else
        fail "candump did not see 123#DEADBEEF: $(cat "$tmp/dump" "$tmp/dump.err")"
    fi
else
    fail "cansend vcan0 123#DEADBEEF failed"
    kill "$dump_pid" 2>/dev/null
fi
rm -rf "$tmp"

# 3. python-can (Debian's python3-can, for Debian's python3) over socketcan.
if /usr/bin/python3 - <<'EOF'
import can

with can.Bus(interface="socketcan", channel="vcan0") as rx, \
        can.Bus(interface="socketcan", channel="vcan0") as tx:
    sent = [
        can.Message(arbitration_id=0x321, data=[1, 2, 3, 4, 5, 6, 7, 8], is_extended_id=False),
        can.Message(arbitration_id=0x1ABCDE01, data=b"\xca\xfe", is_extended_id=True),
    ]
    for m in sent:
        tx.send(m)
    for m in sent:
        got = rx.recv(timeout=5)
        assert got is not None, "no frame received"
        assert (got.arbitration_id, got.is_extended_id, bytes(got.data)) == \
            (m.arbitration_id, m.is_extended_id, bytes(m.data)), "got %r, sent %r" % (got, m)
print("python-can %s: sent and received %d frames" % (can.__version__, len(sent)))
EOF
then
    pass "python-can on vcan0"
else
    fail "python-can on vcan0"
fi

if [ "$fails" -ne 0 ]; then
    echo "FAIL: $fails check(s) failed"
    exit 1
fi
echo "PASS: vcan smoke test"
