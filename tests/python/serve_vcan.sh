#!/bin/sh
# SPDX-License-Identifier: MIT
# `omnisim serve --can vcan0` against can-utils and python-can, a team on
# vcan0 and vcan1, and the CiA 402 profile against python canopen (from the
# venv of tests/python/venv.sh, made on the host first). Runs where vcan0 exists: inside the VM of
# tests/vcan/vm-run, from the source tree:
#
#   tests/python/venv.sh . && tests/vcan/vm-run -- sh tests/python/serve_vcan.sh build/omnisim
set -u
cli=${1:?usage: serve_vcan.sh OMNISIM}
ini=scenarios/paper_fig5.ini
tmp=$(mktemp -d)
fails=0
pass() { echo "PASS: $*"; }
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }

[ -d /sys/class/net/vcan0 ] || { echo "SKIP: no vcan0 here"; exit 77; }

# candump in the background, started only once its socket is bound.
receivers() { cat /proc/net/can/rcvlist_* 2>/dev/null | grep -v 'no entry' | grep -c "${1:-vcan0}"; }
dump() { # dump FILE COUNT FILTER [IFACE]
    iface=${4:-vcan0}
    before=$(receivers "$iface")
    timeout 20 candump -n "$2" -L "$iface,$3" >"$1" 2>&1 &
    dump_pid=$!
    i=0
    while [ $i -lt 100 ] && [ "$(receivers "$iface")" -le "$before" ]; do
        sleep 0.05
        i=$((i + 1))
    done
}
started() { # started ERRFILE
    i=0
    while [ $i -lt 200 ] && ! grep -q "on SocketCAN" "$1" 2>/dev/null; do
        sleep 0.05
        i=$((i + 1))
    done
    grep -q "on SocketCAN" "$1"
}

# 1. lockstep: an RTR is answered, a Sync brings the telemetry burst.
"$cli" serve "$ini" --can vcan0 --clock lockstep --timeout 0 2>"$tmp/lock.err" &
srv=$!
if started "$tmp/lock.err"; then
    dump "$tmp/rtr" 2 1A1:7FF
    cansend vcan0 1A1#R
    if wait "$dump_pid" && grep -q ' 1A1#R' "$tmp/rtr" && grep -Eq ' 1A1#[0-9A-F]{12}$' "$tmp/rtr"; then
        pass "RTR 1A1#R answered with Status: $(grep -E ' 1A1#[0-9A-F]{12}$' "$tmp/rtr")"
    else
        fail "RTR not answered: $(cat "$tmp/rtr")"
    fi
    dump "$tmp/sync" 9 000:000
    cansend vcan0 121#D00700000000
    cansend vcan0 080#
    if wait "$dump_pid" && grep -Eq ' 141#[0-9A-F]{16}$' "$tmp/sync" &&
        grep -Eq ' 1A1#0A0000000[0-9A-F]{3}$' "$tmp/sync"; then
        pass "Sync brought the telemetry at t = 0.01 s"
    else
        fail "no telemetry after Sync: $(cat "$tmp/sync")"
    fi
    kill -TERM "$srv"
    if wait "$srv" && grep -q "socketcan frames_in=3 rtr_in=1" "$tmp/lock.err"; then
        pass "lockstep server stopped cleanly"
    else
        fail "lockstep server: $(cat "$tmp/lock.err")"
    fi
else
    fail "serve --can vcan0 did not start: $(cat "$tmp/lock.err")"
    kill "$srv" 2>/dev/null
fi

# 2. realtime with python-can: commands in, telemetry out, RTR answered.
if /usr/bin/python3 tests/python/vcan_client.py "$cli" "$ini"; then
    pass "python-can drives serve --can vcan0"
else
    fail "python-can on vcan0"
fi

# 3. vcan0 taken down and up while serve runs: told once each way, it carries
#    on (frames meanwhile dropped and counted) and answers again.
waitfor() { # waitfor PATTERN FILE
    i=0
    while [ $i -lt 200 ] && ! grep -q "$1" "$2" 2>/dev/null; do
        sleep 0.05
        i=$((i + 1))
    done
    grep -q "$1" "$2"
}
"$cli" serve "$ini" --can vcan0 --clock realtime 2>"$tmp/down.err" &
srv=$!
if started "$tmp/down.err"; then
    sleep 0.3
    ip link set vcan0 down
    if waitfor "vcan0: the interface is down (Network is down)" "$tmp/down.err"; then
        pass "vcan0 down is reported: $(grep 'interface is down' "$tmp/down.err")"
    else
        fail "vcan0 down not reported: $(cat "$tmp/down.err")"
    fi
    sleep 0.3
    ip link set vcan0 up
    if waitfor "vcan0: the interface is up again" "$tmp/down.err"; then
        pass "vcan0 up again is reported"
    else
        fail "vcan0 up not reported: $(cat "$tmp/down.err")"
    fi
    dump "$tmp/rtr2" 2 1A1:7FF
    cansend vcan0 1A1#R
    if wait "$dump_pid" && grep -Eq ' 1A1#[0-9A-F]{12}$' "$tmp/rtr2"; then
        pass "serve answers again after vcan0 came back"
    else
        fail "no answer after vcan0 came back: $(cat "$tmp/rtr2")"
    fi
    kill -TERM "$srv"
    if wait "$srv" && grep -q "link_downs=1$" "$tmp/down.err" &&
        [ "$(grep -c 'interface is down' "$tmp/down.err")" -eq 1 ]; then
        pass "serve stopped cleanly after the outage, link_downs=1"
    else
        fail "after the outage: $(cat "$tmp/down.err")"
    fi
else
    fail "serve --can vcan0 did not start: $(cat "$tmp/down.err")"
    kill "$srv" 2>/dev/null
fi

# 4. vcan0 removed while serve runs: told, serve stops with exit status 1.
"$cli" serve "$ini" --can vcan0 --clock realtime 2>"$tmp/gone.err" &
srv=$!
if started "$tmp/gone.err"; then
    sleep 0.3
    ip link delete vcan0
    (sleep 20 && kill -TERM "$srv" 2>/dev/null) &
    guard=$!
    wait "$srv"
    rc=$?
    kill "$guard" 2>/dev/null
    if [ "$rc" -eq 1 ] && grep -q "vcan0: the interface is gone" "$tmp/gone.err" &&
        grep -q "stopped (the interface is gone)" "$tmp/gone.err"; then
        pass "vcan0 removed: serve stops with exit 1: $(grep 'is gone (' "$tmp/gone.err")"
    else
        fail "vcan0 removed: exit $rc: $(cat "$tmp/gone.err")"
    fi
else
    fail "serve --can vcan0 did not start: $(cat "$tmp/gone.err")"
    kill "$srv" 2>/dev/null
fi
ip link add dev vcan0 type vcan 2>/dev/null
ip link set up vcan0

# 5. The CiA 402 profile on vcan0 driven by python canopen (PyPI): the venv
#    is made on the host beforehand (the guest has no network and a
#    read-only /), by tests/python/venv.sh.
skips=0
venv_py=build/venv-can/bin/python
if [ -x "$venv_py" ] && "$venv_py" -c 'import canopen' 2>/dev/null; then
    "$venv_py" tests/python/cia402_client.py "$cli" . vcan
    rc=$?
    if [ "$rc" -eq 0 ]; then
        pass "python canopen drives serve --profile cia402 --can vcan0"
    elif [ "$rc" -eq 77 ]; then
        echo "SKIP: python canopen on vcan0 (the reason is above)"
        skips=$((skips + 1))
    else
        fail "python canopen on vcan0 (exit $rc)"
    fi
else
    echo "SKIP: python canopen on vcan0: no venv with canopen in build/venv-can (tests/python/venv.sh makes it on the host)"
    skips=$((skips + 1))
fi

# 6. A team of two on vcan0 and vcan1 (lockstep): robot 2's commands on vcan1,
#    the Sync on vcan0 steps both, each interface gets its robot's telemetry,
#    a KickCmd on vcan1 fires robot 2's kicker (no ball in reach).
team=scenarios/team_pass.ini
ip link add dev vcan1 type vcan 2>/dev/null
ip link set up vcan1
"$cli" serve "$team" --can vcan0,vcan1 --clock lockstep --timeout 0 2>"$tmp/team.err" &
srv=$!
if started "$tmp/team.err"; then
    dump "$tmp/team1" 10 000:000 vcan1
    dump1=$dump_pid
    dump "$tmp/team0" 8 000:000
    cansend vcan1 131#01
    cansend vcan1 121#00000000F401
    cansend vcan1 1C1#9001
    cansend vcan0 080#
    if wait "$dump_pid" && wait "$dump1" && grep -Eq ' 1A1#0A0000000[0-9A-F]{3}$' "$tmp/team0" &&
        grep -Eq 'vcan1 1A1#0A00000021[0-9A-F]{2}$' "$tmp/team1" && ! grep -q ' 1C1#' "$tmp/team0"; then
        pass "team: the Sync on vcan0 brought both robots' telemetry (robot 2's kicker recharging), vcan0 without vcan1's frames"
    else
        fail "team telemetry: vcan0 $(cat "$tmp/team0") vcan1 $(cat "$tmp/team1")"
    fi
    kill -TERM "$srv"
    if wait "$srv" && grep -q "omnisim serve: robot2 kicker kicked=0 no_ball=1 charging=0" "$tmp/team.err" &&
        grep -q "socketcan iface=vcan1 frames_in=3 " "$tmp/team.err" &&
        grep -q "on SocketCAN vcan0,vcan1 team of 2 robots" "$tmp/team.err"; then
        pass "team on vcan0,vcan1 stopped cleanly, robot 2's kick counted"
    else
        fail "team server: $(cat "$tmp/team.err")"
    fi
else
    fail "serve --can vcan0,vcan1 did not start: $(cat "$tmp/team.err")"
    kill "$srv" 2>/dev/null
fi
ip link delete vcan1 2>/dev/null

rm -rf "$tmp"
if [ "$fails" -ne 0 ]; then
    echo "FAIL: $fails check(s) failed"
    exit 1
fi
if [ "$skips" -ne 0 ]; then
    echo "SKIP: serve on vcan0 passed, but $skips part(s) could not run"
    exit 77
fi
echo "PASS: serve on vcan0"
