#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""A robot program over python-can's socketcand interface drives paper_fig5.

usage: pycan_fig5.py OMNISIM ROOT [--speed X]

Starts `omnisim serve scenarios/paper_fig5.ini --tcp 127.0.0.1:0` (realtime
clock), connects with python-can's socketcand bus, sends VelocityCmd (2, 0, 0)
every 20 ms and reads Twist and Pose. Passes when the robot reaches 2 m/s
(1 %) and its final heading matches what `omnisim run` computes for the same
command (the heading settles once the traction forces equalise, so the start
time of the command does not matter). With cantools installed it decodes with
omnisim.dbc, else with struct. Exit 0 pass, 1 fail, 77 skip (no python-can).
"""
import os
import re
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

NODE = 1
TWIST, POSE, STATUS, VEL_CMD = 0x180 + NODE, 0x170 + NODE, 0x1A0 + NODE, 0x120 + NODE


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def run_reference(cli, ini, out):
    subprocess.run([cli, "run", ini, "-o", out, "--no-plots", "--set", "sim.duration=4"],
                   check=True, stdout=subprocess.DEVNULL, timeout=120)
    with open(os.path.join(out, "paper_fig5.csv")) as f:
        head = f.readline().strip().split(",")
        last = None
        for line in f:
            last = line
    row = dict(zip(head, (float(v) for v in last.split(","))))
    return row


def main():
    cli, root = sys.argv[1], sys.argv[2]
    speed = "2"
    if "--speed" in sys.argv:
        speed = sys.argv[sys.argv.index("--speed") + 1]
    ini = os.path.join(root, "scenarios", "paper_fig5.ini")
    tmp = tempfile.mkdtemp(prefix="omnisim-pycan-")
    ref = run_reference(cli, ini, tmp)

    decode = None
    try:
        import cantools
        db = cantools.database.load_file(os.path.join(root, "omnisim.dbc"))

        def decode(fid, data):
            return db.decode_message(fid, bytes(data))
        how = "cantools %s + omnisim.dbc" % cantools.__version__
        cmd = db.get_message_by_name("VelocityCmd").encode({"Vx": 2.0, "Vy": 0.0, "Omega": 0.0})
    except ImportError:
        how = "struct"
        cmd = struct.pack("<hhh", 2000, 0, 0)

    def unpack(fid, data):
        if decode is not None:
            return decode(fid, data)
        if fid == TWIST:
            vx, vy, om = struct.unpack("<hhh", bytes(data[:6]))
            return {"Vx": vx * 1e-3, "Vy": vy * 1e-3, "Omega": om * 1e-3}
        if fid == POSE:
            x, y, h = struct.unpack("<hhh", bytes(data[:6]))
            return {"X": x * 1e-3, "Y": y * 1e-3, "Heading": h * 1e-4}
        return {}

    srv = subprocess.Popen([cli, "serve", ini, "--tcp", "127.0.0.1:0", "--clock", "realtime",
                            "--speed", speed, "--duration", "4"],
                           stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    try:
        line = srv.stderr.readline()
        m = re.search(r"listening on tcp 127\.0\.0\.1:(\d+)", line)
        if not m:
            fail("server did not start: %r" % line)
        port = int(m.group(1))
        bus = can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="can0")
        twist = pose = None
        counts = {}
        next_send = 0.0
        deadline = time.monotonic() + 30
        try:
            while time.monotonic() < deadline:
                now = time.monotonic()
                # After the server stops, read on what it sent before (a slow client).
                running = srv.poll() is None
                if running and now >= next_send:
                    bus.send(can.Message(arbitration_id=VEL_CMD, data=cmd, is_extended_id=False))
                    next_send = now + 0.02
                msg = bus.recv(timeout=0.02 if running else 0.5)
                if msg is None and not running:
                    break
                if msg is None:
                    continue
                fid = msg.arbitration_id & 0x7FF  # python-can 4.1 marks every frame extended
                counts[fid] = counts.get(fid, 0) + 1
                if fid == TWIST and len(msg.data) == 6:
                    twist = unpack(fid, msg.data)
                elif fid == POSE and len(msg.data) == 6:
                    pose = unpack(fid, msg.data)
        except (can.CanError, OSError):
            pass  # the server closed the connection at the end of --duration
        finally:
            bus.shutdown()
        srv.wait(timeout=20)
        summary = srv.stderr.read()
    finally:
        if srv.poll() is None:
            srv.kill()
            srv.wait()
    if srv.returncode != 0:
        fail("serve exited %s:\n%s" % (srv.returncode, summary))
    if twist is None or pose is None:
        fail("no Twist or Pose received (frames by ID: %r)" % counts)
    print("python-can %s (%s): %d Twist, %d Pose frames; last Twist %s, last Pose %s"
          % (can.__version__, how, counts.get(TWIST, 0), counts.get(POSE, 0), twist, pose))
    print("omnisim run at t=%g: heading %.4f, vx %.4f" % (ref["t"], ref["heading"], ref["vx"]))
    if counts.get(TWIST, 0) < 50:
        fail("too few Twist frames: %r" % counts)
    if abs(float(twist["Vx"]) - 2.0) > 0.02 or abs(float(twist["Vy"])) > 0.02:
        fail("robot did not reach (2, 0): %s" % twist)
    if abs(float(pose["Heading"]) - ref["heading"]) > 0.003:
        fail("final heading %s, omnisim run %.4f" % (pose["Heading"], ref["heading"]))
    print("PASS: python-can socketcand drives paper_fig5")
    return 0


if __name__ == "__main__":
    sys.exit(main())
