#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The live view (docs/view.md) against real clients.

usage: view_check.py OMNISIM ROOT MODE

MODE lockstep: `omnisim serve paper_fig5.ini --http --clock lockstep --csv` driven by python-can's
  socketcand bus (VelocityCmd, then Sync frames) while an HTTP client reads /events: every sample
  must equal the CSV's row, cell for cell (the same %.9g numbers), and there must be one per row.
MODE rate: the realtime clock; the samples /events delivers per second of wall time (>= 30).
MODE browser: headless Chromium opens the live page (?snapshot) at two moments of a lockstep run;
  the robot found in each screenshot's pixels must be where the CSV has it, and the replay page
  (`omnisim view`) of a shipped CSV must draw the same field and the robot where that CSV has it.
Exit 0 pass, 1 fail, 77 skip (no python-can, no chromium).
"""
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
import zlib

try:
    import can
except ImportError:
    print("SKIP: python-can is not installed for", sys.executable)
    sys.exit(77)

NODE = 1
VEL_CMD, SYNC, STATUS = 0x120 + NODE, 0x080, 0x1A0 + NODE


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def start_serve(cli, root, clock, tmp, extra=()):
    args = [cli, "serve", os.path.join(root, "scenarios/paper_fig5.ini"), "--tcp", "127.0.0.1:0", "--http",
            "127.0.0.1:0", "--clock", clock, "--timeout", "0", "--csv", os.path.join(tmp, "truth.csv")] + list(extra)
    proc = subprocess.Popen(args, stderr=subprocess.PIPE, text=True)
    tcp = http = None
    deadline = time.time() + 30
    while (tcp is None or http is None) and time.time() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        m = re.search(r"live view on http://127\.0\.0\.1:(\d+)/", line)
        if m:
            http = int(m.group(1))
        m = re.search(r"listening on tcp 127\.0\.0\.1:(\d+)", line)
        if m:
            tcp = int(m.group(1))
    if tcp is None or http is None:
        proc.kill()
        fail("serve did not say where it listens")
    return proc, tcp, http


def finish(proc):
    """The rest of serve's messages, after it ended (by --duration, or SIGTERM)."""
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        fail("serve did not end")
    return err


def velocity(bus, vx, vy, omega):
    bus.send(can.Message(arbitration_id=VEL_CMD, is_extended_id=False,
                         data=struct.pack("<hhh", round(vx * 1000), round(vy * 1000), round(omega * 1000))))


def syncs(bus, count):
    """count Sync frames, each after the Status of the one before (lockstep)."""
    for _ in range(count):
        bus.send(can.Message(arbitration_id=SYNC, is_extended_id=False, data=b""))
        deadline = time.time() + 20
        while time.time() < deadline:
            msg = bus.recv(timeout=1.0)
            if msg is not None and msg.arbitration_id == STATUS:
                break
        else:
            fail("no Status after a Sync")


def read_csv(path):
    with open(path) as f:
        head = f.readline().strip().split(",")
        return head, [line.strip().split(",") for line in f if line.strip()]


def stream_events(port, out, done):
    """The samples of /events (their JSON text, undecoded), until the stream ends."""
    try:
        with urllib.request.urlopen("http://127.0.0.1:%d/events" % port, timeout=60) as r:
            for raw in r:
                line = raw.decode()
                if line.startswith('data: {"t"'):
                    out.append(line[6:].strip())
    except OSError as e:
        out.append("ERROR " + str(e))
    done.set()


def row_of_sample(text, head):
    """The sample's numbers in the CSV's column order, as the text the server sent."""
    # The numbers as sent (not parsed and printed again): "name":number or "name":[n,n,n].
    values = {}
    for name, number in re.findall(r'"(\w+)":(-?[0-9.e+-]+|-?inf|nan)', text):
        values[name] = number
    for name, array in re.findall(r'"(\w+)":\[([^\]]*)\]', text):
        for i, number in enumerate(array.split(",")):
            values["%s%d" % (name, i + 1) if name != "w_set" else "w%d_set" % (i + 1)] = number
    return [values.get(c, "?") for c in head]


def check_lockstep(cli, root, tmp):
    proc, tcp, http = start_serve(cli, root, "lockstep", tmp, ["--duration", "2"])
    samples, done = [], threading.Event()
    reader = threading.Thread(target=stream_events, args=(http, samples, done), daemon=True)
    reader.start()
    time.sleep(0.3)  # the stream is open before the first step
    with can.Bus(interface="socketcand", host="127.0.0.1", port=tcp, channel="can0") as bus:
        velocity(bus, 2.0, 0.0, 0.0)
        syncs(bus, 100)
        velocity(bus, 0.0, 1.0, 1.5)
        bus.send(can.Message(arbitration_id=SYNC, is_extended_id=False, data=b""))
        for _ in range(99):
            bus.send(can.Message(arbitration_id=SYNC, is_extended_id=False, data=b""))
        err = finish(proc)
    done.wait(30)
    if proc.returncode != 0:
        fail("serve exited %d: %s" % (proc.returncode, err[-800:]))
    head, rows = read_csv(os.path.join(tmp, "truth.csv"))
    if any(s.startswith("ERROR") for s in samples):
        fail("/events: " + samples[-1])
    if len(samples) != len(rows):
        fail("/events sent %d samples, the CSV has %d rows" % (len(samples), len(rows)))
    for k, (text, row) in enumerate(zip(samples, rows)):
        sent = row_of_sample(text, head)
        if sent != row:
            bad = [(c, a, b) for c, a, b in zip(head, sent, row) if a != b][:3]
            fail("sample %d differs from the CSV's row: %s" % (k, bad))
    print("PASS: %d samples from /events equal the %d rows of serve --csv, cell for cell" % (len(samples), len(rows)))


def check_rate(cli, root, tmp):
    proc, tcp, http = start_serve(cli, root, "realtime", tmp, ["--duration", "3"])
    count, start = 0, None
    with urllib.request.urlopen("http://127.0.0.1:%d/events" % http, timeout=30) as r:
        for raw in r:
            if raw.startswith(b'data: {"t"'):
                if start is None:
                    start = time.monotonic()
                count += 1
                if time.monotonic() - start > 1.5:
                    break
    elapsed = time.monotonic() - start
    finish(proc)
    rate = (count - 1) / elapsed
    print("realtime: %d samples in %.2f s of wall time: %.0f samples/s (target >= 30)" % (count, elapsed, rate))
    if rate < 30:
        fail("the live view got %.0f samples/s in realtime" % rate)
    print("PASS: rate")


# ---- pixels ---------------------------------------------------------------------------------

def read_png(path):
    data = open(path, "rb").read()
    pos, idat = 8, b""
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    if depth != 8 or colour not in (2, 6):
        fail("%s: not an 8-bit RGB(A) PNG" % path)
    bpp = 4 if colour == 6 else 3
    raw, stride, rows, prev, i = zlib.decompress(idat), width * bpp, [], bytearray(width * bpp), 0
    for _ in range(height):
        kind, line = raw[i], bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if kind == 1:
                line[x] = (line[x] + a) & 255
            elif kind == 2:
                line[x] = (line[x] + b) & 255
            elif kind == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, bpp, rows


def robot_in(path):
    """The field's carpet (its box, px) and the robot's centre on the floor (m): the carpet is the
    RoboCup field, 18 m x 12 m about the origin; the robot's outline is the only dark ink on it."""
    width, height, bpp, rows = read_png(path)
    carpet = bytes.fromhex("d9ead3")
    xs, ys = [], []
    for y in range(height):
        r = rows[y]
        for x in range(width):
            if r[x * bpp:x * bpp + 3] == carpet:
                xs.append(x)
                ys.append(y)
    if not xs:
        fail("%s: no field drawn" % path)
    box = (min(xs), max(xs), min(ys), max(ys))
    dark = [(x, y) for y in range(box[2], box[3]) for x in range(box[0], box[1])
            if max(rows[y][x * bpp:x * bpp + 3]) < 90]
    if len(dark) < 40:
        fail("%s: no robot on the field (%d dark pixels)" % (path, len(dark)))
    cx = sum(p[0] for p in dark) / len(dark)
    cy = sum(p[1] for p in dark) / len(dark)
    sx, sy = (box[1] - box[0] + 1) / 18.0, (box[3] - box[2] + 1) / 12.0
    return box, ((cx - (box[0] + box[1]) / 2) / sx, -(cy - (box[2] + box[3]) / 2) / sy)


def screenshot(url, path):
    subprocess.run(["chromium", "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                    "--force-device-scale-factor=1", "--window-size=1520,720", "--virtual-time-budget=3000",
                    "--user-data-dir=" + path + ".profile", "--screenshot=" + path, url],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120)
    if not os.path.exists(path):
        fail("chromium wrote no screenshot of " + url)


def pose_at(rows, head, t):
    ct, cx, cy = head.index("t"), head.index("x"), head.index("y")
    row = min(rows, key=lambda r: abs(float(r[ct]) - t))
    return float(row[cx]), float(row[cy])


def check_browser(cli, root, tmp):
    if shutil.which("chromium") is None:
        print("SKIP: no chromium on PATH")
        sys.exit(77)
    proc, tcp, http = start_serve(cli, root, "lockstep", tmp)
    shots = []
    with can.Bus(interface="socketcand", host="127.0.0.1", port=tcp, channel="can0") as bus:
        velocity(bus, 2.0, 0.0, 0.0)
        for moment, count in ((1.0, 100), (2.5, 150)):
            syncs(bus, count)
            path = os.path.join(tmp, "live-%.1f.png" % moment)
            screenshot("http://127.0.0.1:%d/?snapshot" % http, path)
            shots.append((moment, path))
        proc.terminate()
        finish(proc)
    head, rows = read_csv(os.path.join(tmp, "truth.csv"))
    found = []
    for moment, path in shots:
        box, (x, y) = robot_in(path)
        # the page shows the last row sent: the row at t is known once the step from t is taken
        want = pose_at(rows, head, moment - 0.001)
        error = ((x - want[0]) ** 2 + (y - want[1]) ** 2) ** 0.5
        print("live page at t = %.1f s: the robot at (%.3f, %.3f) m in the pixels, (%.3f, %.3f) in the CSV: %.3f m apart"
              % (moment, x, y, want[0], want[1], error))
        if error > 0.1:
            fail("the live page's robot is %.3f m from the CSV's at t = %.1f s" % (error, moment))
        found.append((box, (x, y)))
    moved = ((found[1][1][0] - found[0][1][0]) ** 2 + (found[1][1][1] - found[0][1][1]) ** 2) ** 0.5
    if moved < 1.0:
        fail("the robot moved %.3f m between the screenshots" % moved)

    # the replay page of a shipped CSV: the same field, the robot where that CSV has it
    golden = os.path.join(root, "tests/golden/paper_fig5.csv")
    view = subprocess.Popen([cli, "view", golden, "--http", "127.0.0.1:0"], stderr=subprocess.PIPE, text=True)
    line = view.stderr.readline()
    m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
    if m is None:
        view.kill()
        fail("omnisim view did not say where it listens: " + line)
    path = os.path.join(tmp, "replay.png")
    screenshot("http://127.0.0.1:%s/?t=2" % m.group(1), path)
    view.terminate()
    view.communicate(timeout=30)
    if view.returncode != 0:
        fail("omnisim view exited %d on SIGTERM" % view.returncode)
    box, (x, y) = robot_in(path)
    ghead, grows = read_csv(golden)
    want = pose_at(grows, ghead, 2.0)
    error = ((x - want[0]) ** 2 + (y - want[1]) ** 2) ** 0.5
    print("replay page at t = 2 s: the robot at (%.3f, %.3f) m, (%.3f, %.3f) in %s: %.3f m apart; field %s, live %s"
          % (x, y, want[0], want[1], os.path.basename(golden), error, box, found[0][0]))
    if error > 0.1:
        fail("the replay page's robot is %.3f m from the CSV's" % error)
    if box != found[0][0]:
        fail("the replay page draws the field at %s, the live page at %s" % (box, found[0][0]))
    print("PASS: browser")


def main():
    cli, root, mode = sys.argv[1], sys.argv[2], sys.argv[3]
    with tempfile.TemporaryDirectory() as tmp:
        {"lockstep": check_lockstep, "rate": check_rate, "browser": check_browser}[mode](cli, root, tmp)


if __name__ == "__main__":
    main()
