#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""python-can on SocketCAN (vcan0) against `omnisim serve --can vcan0`.

usage: vcan_client.py OMNISIM SCENARIO
Sends VelocityCmd (2, 0, 0) every 20 ms for 3 s of simulated time (realtime
clock), checks the Twist frames follow, and that an RTR frame for Pose is
answered. Exit 0 pass, 1 fail.
"""
import re
import socket
import struct
import subprocess
import sys
import time

import can

SO_RCVBUFFORCE = getattr(socket, "SO_RCVBUFFORCE", 33)  # Linux; root may exceed rmem_max

cli, ini = sys.argv[1], sys.argv[2]
srv = subprocess.Popen([cli, "serve", ini, "--can", "vcan0", "--duration", "3"],
                       stderr=subprocess.PIPE, text=True)
line = srv.stderr.readline()
if "on SocketCAN vcan0" not in line:
    print("FAIL: serve did not start:", line)
    sys.exit(1)
# Only Twist and Pose: the kernel filters the other telemetry (1800 of the
# 2100 frames), so that a slow client (python under an emulated CPU) does not
# overflow its socket's queue.
bus = can.Bus(interface="socketcan", channel="vcan0",
              can_filters=[{"can_id": 0x181, "can_mask": 0x7FF}, {"can_id": 0x171, "can_mask": 0x7FF}])
# Room for all 600 of them (the default queue holds about 200), so that a
# client slower than the bus reads them late but in full.
try:
    bus.socket.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, 4 << 20)
except OSError:
    bus.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
vx = None
twists = 0
rtr_answered = False
rtr_sent = None
next_send = 0.0
end = time.monotonic() + 60
while time.monotonic() < end:
    now = time.monotonic()
    # After the server stops, a slow client still has frames queued: read them.
    running = srv.poll() is None
    if running and now >= next_send:
        bus.send(can.Message(arbitration_id=0x121, data=struct.pack("<hhh", 2000, 0, 0),
                             is_extended_id=False))
        next_send = now + 0.02
        if rtr_sent is None and twists > 20:
            bus.send(can.Message(arbitration_id=0x171, is_remote_frame=True, dlc=6,
                                 is_extended_id=False))
            rtr_sent = now
    msg = bus.recv(timeout=0.02 if running else 0.5)
    if msg is None and not running:
        break
    if msg is None or msg.is_remote_frame:
        continue
    if msg.arbitration_id == 0x181 and len(msg.data) == 6:
        vx = struct.unpack("<hhh", bytes(msg.data))[0] * 1e-3
        twists += 1
    if msg.arbitration_id == 0x171 and rtr_sent is not None and not rtr_answered:
        rtr_answered = True
bus.shutdown()
srv.wait(timeout=30)
summary = srv.stderr.read()
print(summary.strip())
ok = srv.returncode == 0 and vx is not None and abs(vx - 2.0) < 0.05 and twists > 100
m = re.search(r" requests=(\d+)", summary)
ok = ok and rtr_answered and m is not None and int(m.group(1)) >= 1
print("%s: python-can %s, %d Twist frames, last vx %s, RTR answered %s"
      % ("PASS" if ok else "FAIL", can.__version__, twists, vx, rtr_answered))
sys.exit(0 if ok else 1)
