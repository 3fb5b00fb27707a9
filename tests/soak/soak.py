#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Soak test of `omnisim serve --tcp` (make soak; not part of make test).

For each clock (realtime, fast, lockstep): serve on loopback for SECONDS with
32 hostile clients that connect, flood, stall, half-close, trickle and
vanish, and one well-behaved client alongside that connected first (it holds its
slot: a client in rawmode is never evicted). Reports
the server's RSS and open descriptors (/proc/PID/status, /proc/PID/fd) at the
start, after the warm-up and at the end, its counters, the realtime overruns,
and: in lockstep, that the client alongside got the same bytes as in an
undisturbed run; in realtime and fast, that its Requests were answered (90 %
at least: the flood is relayed to it, as on a bus, and its queue may drop an
answer). Overruns are reported, not judged: the hostile clients share the CPU.
Exit status 0 when every check held, 1 otherwise.

    tests/soak/soak.py [--seconds S] [--clock C]... OMNISIM SCENARIO.ini
"""
import argparse
import os
import random
import re
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

HOSTILE = 32
SYNCS_PER_BATCH = 10


def start_server(cli, ini, clock, err_path):
    err = open(err_path, "w")
    proc = subprocess.Popen([cli, "serve", ini, "--tcp", "127.0.0.1:0", "--clock", clock],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err)
    err.close()
    end = time.monotonic() + 20
    while time.monotonic() < end:
        with open(err_path) as f:
            m = re.search(r"listening on tcp 127\.0\.0\.1:(\d+)", f.read())
        if m:
            return proc, int(m.group(1))
        if proc.poll() is not None:
            break
        time.sleep(0.02)
    proc.kill()
    raise RuntimeError("serve did not start: " + open(err_path).read())


def stop_server(proc, err_path):
    proc.send_signal(signal.SIGTERM)
    try:
        rc = proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        rc = proc.wait()
    with open(err_path) as f:
        return rc, f.read()


def usage(pid):
    rss = 0
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss = int(line.split()[1])
    return rss, len(os.listdir("/proc/%d/fd" % pid))


def counters(summary, group):
    m = re.search(r"^omnisim serve: %s (.*)$" % group, summary, re.M)
    return dict(kv.split("=", 1) for kv in m.group(1).split()) if m else {}


class Client:
    """A blocking socketcand client with a receive buffer."""

    def __init__(self, port, timeout=5.0):
        self.s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
        self.s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.buf = b""

    def read_until(self, text, timeout=10.0):
        end = time.monotonic() + timeout
        while text not in self.buf:
            left = end - time.monotonic()
            if left <= 0:
                raise TimeoutError("no %r" % text)
            self.s.settimeout(left)
            got = self.s.recv(65536)
            if not got:
                raise ConnectionError("closed by the server")
            self.buf += got
        i = self.buf.index(text) + len(text)
        out, self.buf = self.buf[:i], self.buf[i:]
        return out

    def handshake(self, bus=b"can0"):
        self.read_until(b"< hi >")
        self.s.sendall(b"< open " + bus + b" >")
        self.read_until(b"< ok >")
        self.s.sendall(b"< rawmode >")
        self.read_until(b"< ok >")

    def close(self, reset=False):
        if reset:
            self.s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        self.s.close()


# ---- the hostile clients ----------------------------------------------------

def hostile(port, seed, stop, tally):
    rnd = random.Random(seed)
    flood = b"< send 12F 6 DE AD BE EF 00 11 >" * 64 + b"garbage \x00\xff<<" * 8
    while not stop.is_set():
        kind = rnd.choice(["vanish", "reset", "silent", "flood", "stall", "half_close",
                           "trickle", "garbage"])
        tally[kind] = tally.get(kind, 0) + 1
        try:
            c = Client(port, timeout=2.0)
        except OSError:
            tally["connect_failed"] = tally.get("connect_failed", 0) + 1
            time.sleep(0.05)
            continue
        try:
            if kind == "vanish":
                c.close()
                continue
            if kind == "reset":
                c.handshake()
                c.s.sendall(b"< send 12F 6 01 02 03 04 05 06 >< send 12")
                c.close(reset=True)
                continue
            if kind == "silent":  # until the open timeout closes it
                c.s.settimeout(0.5)
                end = time.monotonic() + rnd.uniform(1, 15)
                while not stop.is_set() and time.monotonic() < end:
                    try:
                        if c.s.recv(4096) == b"":
                            break
                    except socket.timeout:
                        pass
            elif kind == "flood":  # sends, never reads
                c.handshake()
                c.s.settimeout(0.5)
                end = time.monotonic() + rnd.uniform(0.5, 5)
                while not stop.is_set() and time.monotonic() < end:
                    c.s.sendall(flood)
            elif kind == "stall":  # in rawmode, never reads: its queue fills
                c.handshake()
                stop.wait(rnd.uniform(1, 8))
            elif kind == "half_close":
                c.handshake()
                c.s.sendall(b"< send 12F 6 01 02 03 04 05 06 >< send 12F")
                c.s.shutdown(socket.SHUT_WR)
                c.s.settimeout(0.5)
                end = time.monotonic() + 3
                while not stop.is_set() and time.monotonic() < end:
                    try:
                        if c.s.recv(65536) == b"":
                            break
                    except socket.timeout:
                        pass
            elif kind == "trickle":  # a byte every 0.6 s: the message timeout closes it
                c.read_until(b"< hi >")
                for b in b"< open can0 >":
                    if stop.wait(0.6):
                        break
                    c.s.sendall(bytes([b]))
            elif kind == "garbage":
                c.handshake()
                for _ in range(rnd.randint(1, 50)):
                    c.s.sendall(bytes(rnd.getrandbits(8) for _ in range(rnd.randint(1, 300))))
            c.close(reset=rnd.random() < 0.3)
        except (OSError, TimeoutError, ConnectionError):
            tally["closed_on_it"] = tally.get("closed_on_it", 0) + 1
            try:
                c.close()
            except OSError:
                pass


# ---- the client alongside ---------------------------------------------------

# The hostile clients send only frames of another node (0x12F: node 15's
# VelocityCmd), which the served node ignores without counting them as errors
# (its Status carries its error count); they reach the client alongside
# relayed, as on a bus, and are taken out before the comparison.
FOREIGN = re.compile(rb"< frame 12F [^>]*>")


def lockstep_client(port, batches, pace, stop=None):
    """Handshake, a VelocityCmd, then batches of Syncs each closed by an echo;
    returns the bytes received, frames relayed from other clients removed."""
    c = Client(port)
    c.handshake()
    time.sleep(0.06)
    out = []
    c.s.sendall(b"< send 121 6 D0 07 00 00 00 00 >")
    for k in range(batches):
        c.s.sendall(b"< send 80 0 >" * SYNCS_PER_BATCH + b"< echo >")
        out.append(FOREIGN.sub(b"", c.read_until(b"< echo >", timeout=30)))
        if pace > 0:
            time.sleep(pace)
    c.close()
    return b"".join(out)


def probe_client(port, stop, result):
    """realtime/fast: a Request every second, answered within 2 s."""
    c = Client(port)
    c.handshake()
    asked = answered = 0
    c.s.settimeout(0.1)
    while not stop.is_set():
        c.s.sendall(b"< send 1F1 1 A1 >")
        asked += 1
        end = time.monotonic() + 2
        seen = False
        while time.monotonic() < end and not seen:
            try:
                got = c.s.recv(1 << 20)
            except socket.timeout:
                continue
            if not got:
                result["closed"] = True
                return
            c.buf = (c.buf + got)[-4096:]
            if b"< frame 1A1 " in c.buf:
                seen = True
                c.buf = b""
        answered += seen
        stop.wait(max(0.0, end - 1 - time.monotonic()))
    result["asked"], result["answered"] = asked, answered
    c.close()


def soak(cli, ini, clock, seconds):
    tmp = tempfile.mkdtemp(prefix="omnisim-soak-")
    err = os.path.join(tmp, "serve.err")
    ok = True
    batches = max(1, int(seconds * 2))  # lockstep: two batches a second
    reference = None
    if clock == "lockstep":
        proc, port = start_server(cli, ini, "lockstep", err)
        reference = lockstep_client(port, batches, 0)
        stop_server(proc, err)
    proc, port = start_server(cli, ini, clock, err)
    stop = threading.Event()
    result = {}
    if clock == "lockstep":
        along = threading.Thread(target=lambda: result.setdefault(
            "bytes", lockstep_client(port, batches, max(0.0, seconds / batches - 0.01))))
    else:
        along = threading.Thread(target=probe_client, args=(port, stop, result))
    along.start()
    time.sleep(0.5)  # it holds its slot before the others come
    start = usage(proc.pid)
    tallies = [{} for _ in range(HOSTILE)]
    threads = [threading.Thread(target=hostile, args=(port, i, stop, tallies[i]), daemon=True)
               for i in range(HOSTILE)]
    for t in threads:
        t.start()
    t0 = time.monotonic()
    warm = None
    while time.monotonic() - t0 < seconds:
        time.sleep(1)
        if warm is None and time.monotonic() - t0 >= min(10, seconds / 6):
            warm = usage(proc.pid)
    stop.set()
    for t in threads:
        t.join(timeout=30)
    along.join(timeout=120)
    time.sleep(12)  # the open timeout (10 s) has closed every leftover
    end = usage(proc.pid)
    rc, summary = stop_server(proc, err)
    tcp = counters(summary, "tcp")
    rt = counters(summary, "realtime")
    kinds = {}
    for t in tallies:
        for k, v in t.items():
            kinds[k] = kinds.get(k, 0) + v
    print("soak %s: %g s, %d hostile clients: %s" % (
        clock, seconds, HOSTILE, " ".join("%s=%d" % kv for kv in sorted(kinds.items()))))
    print("  RSS kB start=%d warm=%d end=%d; fds start=%d warm=%d end=%d" % (
        start[0], warm[0] if warm else -1, end[0], start[1], warm[1] if warm else -1, end[1]))
    print("  tcp " + " ".join("%s=%s" % (k, tcp.get(k, "?")) for k in (
        "accepted", "refused", "evicted", "open_timeouts", "message_timeouts",
        "closed_mid_message", "garbage_bytes", "frames_in", "dropped", "max_concurrent")))
    if rt:
        print("  realtime ticks=%s overruns=%s resyncs=%s late_p99_us=%s late_max_us=%s" % (
            rt.get("ticks"), rt.get("overruns"), rt.get("resyncs"), rt.get("late_p99_us"),
            rt.get("late_max_us")))
    if rc != 0:
        print("  FAIL: serve exit status %d" % rc)
        ok = False
    if end[1] > start[1]:
        print("  FAIL: descriptors grew from %d to %d" % (start[1], end[1]))
        ok = False
    if warm and end[0] > warm[0] + 1024:
        print("  FAIL: RSS grew by %d kB after the warm-up" % (end[0] - warm[0]))
        ok = False
    if clock == "lockstep":
        got = result.get("bytes")
        same = got == reference
        print("  lockstep client alongside: %d bytes, %s the undisturbed run's %d" % (
            len(got or b""), "identical to" if same else "DIFFERENT from", len(reference)))
        ok = ok and same
    else:
        asked, answered = result.get("asked", 0), result.get("answered", 0)
        # The flood is relayed to it as on a bus, far beyond what a CAN bus
        # carries: its queue may drop an answer now and then, never most.
        print("  client alongside: %d of %d Requests answered within 2 s%s" % (
            answered, asked, ", closed by the server" if result.get("closed") else ""))
        ok = ok and not result.get("closed") and asked > 0 and answered >= 0.9 * asked
    print("  %s" % ("PASS" if ok else "FAIL"))
    sys.stdout.flush()
    for name in os.listdir(tmp):
        os.unlink(os.path.join(tmp, name))
    os.rmdir(tmp)
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float,
                    default=float(os.environ.get("SOAK_SECONDS", "600")))
    ap.add_argument("--clock", action="append", choices=["realtime", "fast", "lockstep"])
    ap.add_argument("cli")
    ap.add_argument("ini")
    a = ap.parse_args()
    if not 1 <= a.seconds <= 86400:
        ap.error("--seconds: 1 to 86400")
    ok = True
    for clock in a.clock or ["realtime", "fast", "lockstep"]:
        ok = soak(a.cli, a.ini, clock, a.seconds) and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
