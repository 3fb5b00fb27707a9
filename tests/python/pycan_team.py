#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Two robot programs over python-can's socketcand interface drive a team.

usage: pycan_team.py OMNISIM ROOT

Starts `omnisim serve scenarios/team_pass.ini --tcp 127.0.0.1:0 --clock
lockstep --csv DIR` (two robots and a ball; robot 1 on bus can0, robot 2 on can1, both
node 1) and connects three python-can buses: a controller on can0, one on
can1 and a listener on can0. The can0 controller sends the Syncs (one clock
for the team), drives robot 1 forward at 1 m/s with its dribbler on onto the
ball, stops at t = 1.5 s and kicks (0.4 N s); the can1 controller turns robot
2 at 0.5 rad/s. Passes when:
- each robot's Twist shows its own command (robot 1 1 m/s and no turn,
  robot 2 0.5 rad/s and no drive): the two node 1s do not hear each other;
- no frame a controller sends reaches the other bus (its only client sees
  only its robot's telemetry), while the listener on can0 sees the can0
  controller's frames (bus semantics);
- robot 1's Status says it holds the ball before the kick and recharges
  after it (flags bits 4, 5), and the summary's ball has left robot 1's
  mouth, moving away along +x at more than 1 m/s;
- --csv DIR wrote what `omnisim run -o DIR` writes for a team: each robot's
  CSV shows its command, the ball's CSV the ball held, then kicked away.
Exit 0 pass, 1 fail, 77 skip (no python-can).
"""
import csv
import logging
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time

try:
    import can
except ImportError:
    print("SKIP: python-can is not installed for", sys.executable)
    sys.exit(77)

# python-can's socketcand bus warns of every frame split across its reads
logging.getLogger("can").setLevel(logging.ERROR)

NODE = 1
SYNC = 0x080
VEL_CMD, DRIVE, DRIBBLE, KICK = 0x120 + NODE, 0x130 + NODE, 0x1B0 + NODE, 0x1C0 + NODE
TWIST, STATUS = 0x180 + NODE, 0x1A0 + NODE
SENT = {SYNC, VEL_CMD, DRIVE, DRIBBLE, KICK}  # what the controllers send
PERIOD = 0.01  # can.period: one Sync, 10 ms
HOLDING, RECHARGING = 0x10, 0x20


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def frame(fid, data=b""):
    return can.Message(arbitration_id=fid, data=data, is_extended_id=False)


def velocity(vx, vy, omega):
    return frame(VEL_CMD, struct.pack("<hhh", round(vx * 1e3), round(vy * 1e3), round(omega * 1e3)))


class Robot:
    """A controller's view of its robot: the last Twist and every Status."""

    def __init__(self, name, bus):
        self.name, self.bus = name, bus
        self.twist = None
        self.status = []  # (time, flags)
        self.leaked = []  # controllers' frames from the other bus
        self.frames = 0

    def read_until(self, step):
        """Reads until the Status of the state at `step` steps of 10 ms."""
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            msg = self.bus.recv(timeout=1.0)
            if msg is None:
                continue
            self.frames += 1
            fid = msg.arbitration_id & 0x7FF  # python-can 4.1 marks every frame extended
            if fid in SENT:
                self.leaked.append(fid)
            elif fid == TWIST and len(msg.data) == 6:
                vx, vy, om = struct.unpack("<hhh", bytes(msg.data))
                self.twist = (vx * 1e-3, vy * 1e-3, om * 1e-3)
            elif fid == STATUS and len(msg.data) == 6:
                ms, flags = struct.unpack("<IB", bytes(msg.data[:5]))
                self.status.append((ms * 1e-3, flags))
                if round(ms / (PERIOD * 1e3)) >= step:
                    return
        fail("%s: no Status for step %d in 10 s" % (self.name, step))

    def flags_between(self, t0, t1):
        flags = 0
        for t, f in self.status:
            if t0 <= t <= t1:
                flags |= f
        return flags


def main():
    cli, root = sys.argv[1], sys.argv[2]
    ini = os.path.join(root, "scenarios", "team_pass.ini")
    out = tempfile.mkdtemp(prefix="omnisim-pycan-team-")
    srv = subprocess.Popen([cli, "serve", ini, "--tcp", "127.0.0.1:0", "--clock", "lockstep", "--timeout", "0",
                            "--csv", out],
                           stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    try:
        line = srv.stderr.readline()
        m = re.search(r"listening on tcp 127\.0\.0\.1:(\d+) buses can0,can1 ", line)
        if not m:
            fail("server did not start with buses can0, can1: %r" % line)
        port = int(m.group(1))
        buses = [can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel=ch)
                 for ch in ("can0", "can1", "can0")]
        r1, r2 = Robot("robot 1", buses[0]), Robot("robot 2", buses[1])
        listener = buses[2]
        time.sleep(0.1)  # past the server's hold after rawmode
        try:
            for bus in (buses[0], buses[1]):
                bus.send(frame(DRIVE, b"\x01"))
                bus.send(frame(DRIBBLE, b"\x01"))
            buses[0].send(velocity(1.0, 0.0, 0.0))
            buses[1].send(velocity(0.0, 0.0, 0.5))
            twist_at = {}
            for step in range(1, 301):
                if step == 151:  # t = 1.5 s: robot 1 stops and kicks
                    buses[0].send(velocity(0.0, 0.0, 0.0))
                    buses[0].send(frame(KICK, struct.pack("<H", 400)))
                buses[0].send(frame(SYNC))
                r1.read_until(step)
                r2.read_until(step)
                if step == 120:
                    twist_at[1], twist_at[2] = r1.twist, r2.twist
            heard = {}
            deadline = time.monotonic() + 2
            while time.monotonic() < deadline:
                msg = listener.recv(timeout=0.2)
                if msg is None:
                    break
                fid = msg.arbitration_id & 0x7FF
                heard[fid] = heard.get(fid, 0) + 1
        finally:
            for bus in buses:
                bus.shutdown()
        srv.send_signal(2)
        srv.wait(timeout=20)
        summary = srv.stderr.read()
    finally:
        if srv.poll() is None:
            srv.kill()
            srv.wait()
    if srv.returncode != 0:
        fail("serve exited %s:\n%s" % (srv.returncode, summary))
    print("python-can %s: robot 1 %d frames, robot 2 %d frames; at t = 1.2 s robot 1 Twist %s, robot 2 Twist %s"
          % (can.__version__, r1.frames, r2.frames, twist_at[1], twist_at[2]))
    ok = True

    def check(cond, what):
        nonlocal ok
        print("%s: %s" % ("PASS" if cond else "FAIL", what))
        ok = ok and cond

    vx1, vy1, om1 = twist_at[1]
    vx2, vy2, om2 = twist_at[2]
    check(abs(vx1 - 1.0) < 0.03 and abs(om1) < 0.02, "robot 1 drives at 1 m/s, no turn (%s)" % (twist_at[1],))
    check(abs(om2 - 0.5) < 0.02 and abs(vx2) < 0.02 and abs(vy2) < 0.02,
          "robot 2 turns at 0.5 rad/s, no drive (%s)" % (twist_at[2],))
    check(not r1.leaked and not r2.leaked,
          "no controller's frame on the other bus (can0 got %s, can1 got %s)"
          % (sorted(set(r1.leaked)), sorted(set(r2.leaked))))
    check(heard.get(SYNC, 0) == 300 and heard.get(VEL_CMD, 0) == 2 and heard.get(KICK, 0) == 1
          and heard.get(DRIBBLE, 0) == 1,
          "the listener on can0 heard the can0 controller's frames (Sync %d, VelocityCmd %d, KickCmd %d, "
          "DribblerCmd %d)" % (heard.get(SYNC, 0), heard.get(VEL_CMD, 0), heard.get(KICK, 0),
                               heard.get(DRIBBLE, 0)))
    check(r1.flags_between(1.2, 1.5) & HOLDING != 0, "robot 1 holds the ball before the kick (Status bit 4)")
    check(r1.flags_between(1.52, 1.6) & RECHARGING != 0 and r1.flags_between(1.6, 1.7) & HOLDING == 0,
          "robot 1 recharges after the kick and no longer holds the ball (bits 5, 4)")
    check(r2.flags_between(0.0, 3.0) & RECHARGING == 0, "robot 2 never kicked")
    m = re.search(r"omnisim serve: robot1 kicker kicked=(\d+) ", summary)
    check(m is not None and m.group(1) == "1", "serve counts one kick of the ball by robot 1")
    m = re.search(r"omnisim serve: ball x=(\S+) y=\S+ vx=(\S+) vy=\S+ phase=(\w+) holder=(\d+)", summary)
    if m is None:
        fail("no ball line in the summary:\n%s" % summary)
    bx, bvx, phase, holder = float(m.group(1)), float(m.group(2)), m.group(3), int(m.group(4))
    check(holder != 1 and bx > 0.8 and bvx > 1.0,
          "the kicked ball left robot 1 along +x: x = %.3f m, vx = %.3f m/s, %s (holder %d)" % (bx, bvx, phase, holder))
    rows = {}
    for name in ("team_pass-robot1", "team_pass-robot2", "team_pass-ball"):
        path = os.path.join(out, name + ".csv")
        if not os.path.exists(path):
            fail("serve --csv %s did not write %s.csv:\n%s" % (out, name, summary))
        with open(path) as f:
            rows[name] = {round(float(r["t"]), 6): r for r in csv.DictReader(f)}
    shutil.rmtree(out)
    robot1, robot2, ball = rows["team_pass-robot1"], rows["team_pass-robot2"], rows["team_pass-ball"]
    check(len(robot1) == len(robot2) == len(ball) == 301 and max(ball) == 3.0,
          "--csv wrote each robot's and the ball's rows, t = 0 to 3 s every 10 ms (%d, %d, %d rows)"
          % (len(robot1), len(robot2), len(ball)))
    check(abs(float(robot1[1.2]["vx"]) - 1.0) < 0.01 and abs(float(robot2[1.2]["omega"]) - 0.5) < 0.01,
          "the CSVs: robot 1 at 1 m/s, robot 2 turning at 0.5 rad/s at t = 1.2 s (%s, %s)"
          % (robot1[1.2]["vx"], robot2[1.2]["omega"]))
    check(ball[1.4]["state"] == "held" and ball[1.6]["state"] in ("sliding", "rolling")
          and float(ball[3.0]["x"]) > float(ball[1.6]["x"]) + 1.0,
          "the ball's CSV: held at t = 1.4 s, %s at 1.6 s, then more than 1 m on (x %s to %s)"
          % (ball[1.6]["state"], ball[1.6]["x"], ball[3.0]["x"]))
    m = re.search(r"omnisim serve: ball x=(\S+) ", summary)
    check(abs(float(ball[3.0]["x"]) - bx) < 1e-6, "the ball's last row is the summary's ball (%s, %s)"
          % (ball[3.0]["x"], m.group(1)))
    if not ok:
        print(summary)
        return 1
    print("PASS: python-can drives a team of two on can0 and can1")
    return 0


if __name__ == "__main__":
    sys.exit(main())
