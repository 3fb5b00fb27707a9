#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""python canopen (PyPI) drives `omnisim serve --profile cia402`, as a robot's
CANopen master drives three EPOS4-like servo drives.

usage: cia402_client.py OMNISIM ROOT tcp|vcan [--only NAME,...] [--list]

tcp:  serve --tcp 127.0.0.1:0 (socketcand), python canopen through python-can's
      socketcand interface; then the lockstep comparison with the omnisim profile.
vcan: serve --can vcan0 (SocketCAN; inside the VM of tests/vcan/vm-run),
      python canopen through python-can's socketcan interface.

The script starts the servers itself (scenarios/paper_fig5.ini, realtime
clock, --node 5: the wheels are nodes 5, 6, 7) and checks, with
canopen.import_od(ROOT/omnisim.eds) and canopen.BaseNode402:

  bootup     boot-up frames after NMT reset communication (vcan: also at start)
  heartbeat  0x1017 heartbeats of the three nodes: period, state byte
  eds        every entry of the EDS answers an upload with its type's length
             (and after reset communication its 0x1000-0x1FFF default), and
             (tcp) nothing the drive answers in 0x1000-0x1FFF and 0x6000-0x67FF
             (every index at sub-index 0, every sub-index of an index that
             exists) is missing from the EDS
  sdo        segmented upload of 0x1008; aborts 0x06020000, 0x06090011,
             0x06010002, 0x06070010, 0x06090030, 0x05040001 as python canopen
             reports them
  setup      setup_402_state_machine() reads every PDO configuration over SDO:
             the factory mapping of the spec; NMT start
  enable     op_mode and state = 'OPERATION ENABLED'; supported modes
  pv         profile velocity: 0x60FF by RPDO4 and by SDO, 0x606C by TPDO4 and
             by SDO within one encoder count per controller period plus 1 %
             after the ramp, target reached (statusword bit 10)
  csv        cyclic synchronous velocity with python canopen's SYNC producer
  cst        cyclic synchronous torque: 0x6077 follows 0x6071, the wheel turns
  remap      TPDO4 remapped with pdo.save(): too long (0x06040042), not
             mappable (0x06040041), then 0x6064 + 0x606C received as mapped;
             mapping an enabled PDO is refused (0x08000022)
  nmt        NMT stop: no PDOs, no SDO answers, heartbeat 0x04; start again
  fault      heartbeat consumer 0x1016 on the master's heartbeats: they stop,
             EMCY 0x8130, FAULT; reset_from_fault() brings OPERATION ENABLED
  reset      reset communication restores the factory TPDO mapping
  lockstep   (tcp only) three drives in CSV at the wheel speeds of (2, 0, 0)
             move the robot as VelocityCmd (2, 0, 0) does: serve --csv of both
             runs compared column by column (tolerances in lockstep_compare)

Exit 0 pass, 1 fail, 77 skip (no python canopen, no omnisim.eds, no vcan0),
with a reason on stdout.
"""
import argparse
import bisect
import csv
import logging
import math
import os
import re
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time

try:
    import can
    import canopen
    from canopen.profiles.p402 import BaseNode402
    from canopen.sdo import SdoAbortedError, SdoCommunicationError
except ImportError as e:
    print("SKIP: python canopen or python-can is not installed for %s (%s)" % (sys.executable, e))
    sys.exit(77)

SCENARIO = "scenarios/paper_fig5.ini"
BASE_NODE = 5          # --node: wheel i is node BASE_NODE + i - 1
MASTER = 0x7F          # the master's node id for the heartbeat consumer
CHECKS = ["bootup", "heartbeat", "eds", "sdo", "setup", "enable", "pv", "csv", "cst",
          "remap", "nmt", "fault", "reset", "lockstep"]

# ---- results ------------------------------------------------------------------

failures = []


def ok(what):
    print("PASS: %s" % what, flush=True)


def bad(what):
    print("FAIL: %s" % what, flush=True)
    failures.append(what)


def check(cond, what):
    (ok if cond else bad)(what)
    return cond


class Abort(Exception):
    """A check that cannot go on: the later ones may still run."""


def expect_abort(fn, code, what):
    """fn() must raise SdoAbortedError with the abort code."""
    try:
        fn()
    except SdoAbortedError as e:
        return check(e.code == code, "%s: abort 0x%08X (python canopen: %s)" % (what, e.code, e)
                     if e.code == code else "%s: abort 0x%08X, expected 0x%08X" % (what, e.code, code))
    except SdoCommunicationError as e:
        bad("%s: no abort but %s, expected 0x%08X" % (what, e, code))
        return False
    bad("%s: accepted, expected abort 0x%08X" % (what, code))
    return False


# ---- the scenario ----------------------------------------------------------------


def scenario_values(cli, ini):
    """Every resolved parameter (`omnisim check`), as floats where they parse."""
    out = subprocess.run([cli, "check", ini], check=True, capture_output=True, text=True,
                         timeout=60).stdout
    vals = {}
    for line in out.splitlines():
        m = re.match(r"^([a-z_0-9.]+) = (\S+)", line)
        if m:
            try:
                vals[m.group(1)] = float(m.group(2))
            except ValueError:
                vals[m.group(1)] = m.group(2)
    return vals


def wheel_rpm(sc, vx, vy, omega):
    """Motor-shaft rpm of each wheel for a body velocity, by docs/model.md:
    r_i w_i = -sin(alpha_i) vx + cos(alpha_i) vy + L_i omega, times the gear."""
    rpm = []
    for i in range(1, int(sc["robot.wheels"]) + 1):
        a = math.radians(sc["wheel.%d.angle_deg" % i])
        r, dist = sc["wheel.%d.radius" % i], sc["wheel.%d.distance" % i]
        w = (-math.sin(a) * vx + math.cos(a) * vy + dist * omega) / r
        rpm.append(w * sc["gear.ratio"] * 60 / (2 * math.pi))
    return rpm


# ---- the bus -----------------------------------------------------------------------


class Recorder(can.Listener):
    """Every frame received, with the monotonic time it came, in time order
    overall and per COB-ID: since() bisects instead of scanning, and holds the
    lock (which the receiving thread needs) for a slice, not for a pass over
    every frame so far (in the VM's emulated CPU such passes delayed the
    reception of SDO answers past their timeout)."""

    def __init__(self):
        self.times, self.frames = [], []
        self.by_cob = {}
        self.lock = threading.Lock()

    def on_message_received(self, msg):
        if msg.is_error_frame:
            return
        t = time.monotonic()
        f = (t, msg.arbitration_id & 0x1FFFFFFF, bytes(msg.data), msg.is_remote_frame)
        with self.lock:
            self.times.append(t)
            self.frames.append(f)
            times, frames = self.by_cob.setdefault(f[1], ([], []))
            times.append(t)
            frames.append(f)

    def since(self, t0, cob=None, t1=None):
        with self.lock:
            times, frames = (self.times, self.frames) if cob is None else self.by_cob.get(cob, ([], []))
            i = bisect.bisect_left(times, t0)
            j = len(times) if t1 is None else bisect.bisect_left(times, t1)
            return frames[i:j]

    def stop(self):
        pass


class Server:
    """`omnisim serve` in the background; stderr kept for the summary."""

    def __init__(self, cmd):
        self.cmd = cmd
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True)
        self.lines = []
        self.ready = threading.Event()
        self.port = None
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))
            m = re.search(r"listening on tcp \S+:(\d+)", line)
            if m:
                self.port = int(m.group(1))
                self.ready.set()
            if "on SocketCAN" in line:
                self.ready.set()
        self.ready.set()

    def wait_ready(self, timeout=20):
        self.ready.wait(timeout)
        if self.proc.poll() is not None or not (self.port or any("on SocketCAN" in l for l in self.lines)):
            raise Abort("serve did not start: %s\n%s" % (" ".join(self.cmd), "\n".join(self.lines)))

    def stop(self, sig=signal.SIGTERM, timeout=30):
        if self.proc.poll() is None and sig is not None:
            self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.reader.join(timeout=5)
        return self.proc.returncode

    def text(self):
        return "\n".join(self.lines)


def connect(transport, port):
    net = canopen.Network()
    rec = Recorder()
    net.listeners.append(rec)
    if transport == "tcp":
        net.connect(interface="socketcand", host="127.0.0.1", port=port, channel="can0")
    else:
        net.connect(interface="socketcan", channel="vcan0")
    return net, rec


# ---- helpers on a node ------------------------------------------------------------


def cw_now(node):
    """The controlword python canopen last sent (RPDO1's 0x6040)."""
    return node.rpdo[1][0x6040].raw


def send_rpdo(node, n, **values):
    """RPDO n with the given entries (index in hex: v6071=...), its controlword
    bytes kept at the current one: python canopen sends an RPDO whole, and the
    factory RPDO2-4 all carry 0x6040, so a stale 0 there would disable the drive."""
    pdo = node.rpdo[n]
    pdo[0x6040].raw = cw_now(node)
    for k, v in values.items():
        pdo[int(k[1:], 16)].raw = v
    pdo.transmit()


def set_mode(node, name):
    """op_mode through python canopen (RPDO2: 0x6040 + 0x6060)."""
    node.rpdo[2][0x6040].raw = cw_now(node)
    node.op_mode = name  # logs and swallows a timeout: read back by the caller


def wait_until(cond, timeout, step=0.02):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(step)
    return cond()


TPDO_WAIT = 0.5  # s; longer in the VM (Session)


def tpdo_value(node, index, timeout=None):
    """The value of index in the next TPDO that carries it."""
    timeout = TPDO_WAIT if timeout is None else timeout
    pdo = node.tpdo_pointers[index].pdo_parent
    if pdo.wait_for_reception(timeout) is None:
        raise Abort("node %d: no TPDO with 0x%04X within %g s" % (node.id, index, timeout))
    return node.tpdo_values[index]


# ---- the checks -------------------------------------------------------------------


class Session:
    def __init__(self, args, sc):
        self.args = args
        self.sc = sc
        self.ids = [BASE_NODE + i for i in range(int(sc["robot.wheels"]))]
        self.eds_path = os.path.join(args.root, "omnisim.eds")
        self.net = self.rec = self.srv = None
        self.nodes = []
        self.sync_on = False
        # One encoder count per controller period, in motor rpm: the resolution
        # of a speed measured over one period.
        cpr = sc.get("encoder.cpr", 0) or 0
        self.count_rpm = 60.0 / (cpr * sc["controller.period"]) if cpr else 1.0
        # On vcan0 the client runs in the test VM, on an emulated (TCG) CPU
        # some 50 times slower than the host, beside the server: at the
        # factory 10 ms event timers (1200 TPDO frames/s from three drives)
        # python canopen falls ever further behind the bus and SDO answers
        # come too late. There setup(), after checking the factory values,
        # sets the event timers and inhibit times to 200 ms and the heartbeats to 500 ms over
        # SDO; SDO and TPDO waits are longer, and frames may be seen up to
        # `lag` s after they were sent. The timing itself is checked over TCP.
        slow = args.transport != "tcp"
        self.event_ms = 200 if slow else 10
        self.hb_ms = 500 if slow else 100
        self.sdo_timeout = 3.0 if slow else 0.3
        self.lag = 0.3 if slow else 0.03
        # and the simulation at half speed there (--speed 0.5): half the
        # server's work; waits for the physics (ramps, settling) are in
        # simulated time, self.sim(s) in wall time
        # (a quarter in the run whose server is built with the sanitizers,
        # two to three times slower: OMNISIM_SANITIZE, from make test)
        self.speed = (0.25 if os.environ.get("OMNISIM_SANITIZE") else 0.5) if slow else 1.0
        global TPDO_WAIT
        TPDO_WAIT = 4 * self.event_ms / 1000.0 + (3.0 if slow else 0.4)

    # -- start ----------------------------------------------------------------
    def start(self):
        a = self.args
        cmd = [a.cli, "serve", os.path.join(a.root, SCENARIO), "--profile", "cia402",
               "--node", str(BASE_NODE), "--clock", "realtime", "--speed", "%g" % self.speed]
        if a.transport == "tcp":
            self.srv = Server(cmd + ["--tcp", "127.0.0.1:0"])
            self.srv.wait_ready()
            self.net, self.rec = connect("tcp", self.srv.port)
        else:
            # Listen first: the boot-up at start is on the bus.
            self.net, self.rec = connect("vcan", None)
            self.t_start = time.monotonic()
            self.srv = Server(cmd + ["--can", "vcan0"])
            self.srv.wait_ready()
        for n in self.ids:
            node = BaseNode402(n, self.eds_path)
            node.sdo.RESPONSE_TIMEOUT = self.sdo_timeout
            if self.event_ms != 10:  # BaseNode402's waits, for the VM's slower TPDOs
                for name in ("TIMEOUT_RESET_FAULT", "TIMEOUT_SWITCH_OP_MODE",
                             "TIMEOUT_SWITCH_STATE_FINAL", "TIMEOUT_SWITCH_STATE_SINGLE"):
                    setattr(node, name, 8 * getattr(BaseNode402, name))
                node.TIMEOUT_CHECK_TPDO = 3 * self.event_ms / 1000.0 + self.lag + 0.5
            self.net.add_node(node)
            self.nodes.append(node)

    def stop(self):
        if self.net is not None:
            self.sync(False)
            self.net.disconnect()
        rc = self.srv.stop() if self.srv is not None else None
        if self.srv is not None:
            summary = [l for l in self.srv.lines if "omnisim serve" in l or "=" in l]
            print("serve said:\n  " + "\n  ".join(summary[-12:]))
            check(rc == 0, "serve --profile cia402 stopped cleanly on SIGTERM (exit %s)" % rc)

    # -- bootup -----------------------------------------------------------------
    def bootup(self):
        if self.args.transport == "vcan":
            got = [n for n in self.ids
                   if any(d == b"\x00" for _, _, d, _ in self.rec.since(self.t_start, 0x700 + n))]
            check(got == self.ids, "boot-up (0x700+id, 00) of nodes %s at start, seen on vcan0: %s"
                  % (self.ids, got))
        t0 = time.monotonic()
        self.net.nmt.state = "RESET COMMUNICATION"  # to all nodes (id 0)
        time.sleep(0.5)
        for n in self.ids:
            # (a heartbeat sent before the reset may be seen after it, in the VM)
            fr = [f for f in self.rec.since(t0, 0x700 + n) if f[2] == b"\x00" or f[0] > t0 + self.lag]
            datas = [d for _, _, d, _ in fr]
            check(datas[:1] == [b"\x00"] and b"\x7f" in datas[1:],
                  "node %d: boot-up after reset communication, then heartbeats 7F (%d frames %s)"
                  % (n, len(fr), " ".join(d.hex() for d in datas[:4])))

    # -- heartbeat --------------------------------------------------------------
    def heartbeat(self):
        t0 = time.monotonic()
        time.sleep(1.05)
        period = {}
        for node in self.nodes:
            fr = self.rec.since(t0, 0x700 + node.id)
            ts = [t for t, _, d, _ in fr]
            states = set(d for _, _, d, _ in fr)
            if len(ts) >= 3:
                period[node.id] = (ts[-1] - ts[0]) / (len(ts) - 1)
            p = period.get(node.id, float("nan"))
            check(states == {b"\x7f"} and abs(p - 0.1) < 0.02,
                  "node %d: heartbeat every %.1f ms (0x1017 = 100 ms, 20 ms allowed), state %s"
                  % (node.id, p * 1e3, " ".join(sorted(s.hex() for s in states))))
            check(node.nmt.state == "PRE-OPERATIONAL",
                  "node %d: python canopen's NMT state from the heartbeat: %s" % (node.id, node.nmt.state))
        # 0x1017 written: the period follows.
        node = self.nodes[0]
        node.sdo[0x1017].raw = 50
        time.sleep(0.06)
        t0 = time.monotonic()
        time.sleep(0.52)
        ts = [t for t, _, _, _ in self.rec.since(t0, 0x700 + node.id)]
        node.sdo[0x1017].raw = 100
        p = (ts[-1] - ts[0]) / (len(ts) - 1) if len(ts) >= 3 else float("nan")
        check(abs(p - 0.05) < 0.015, "node %d: 0x1017 = 50 ms: heartbeat every %.1f ms" % (node.id, p * 1e3))

    # -- eds --------------------------------------------------------------------
    def raw_upload(self, node, index, sub):
        """('data', bytes, size indicated) | ('abort', code) | ('none',): one upload,
        the raw protocol through python canopen's SDO client."""
        try:
            fp = node.sdo.open(index, sub, buffering=0)
            size = fp.size
            data = fp.read()
            return ("data", bytes(data), size)
        except SdoAbortedError as e:
            return ("abort", e.code)
        except SdoCommunicationError as e:
            return ("none", str(e))

    def exists_answer(self, node, index, sub):
        """Whether the drive has index:sub, with one initiate request only
        (a segmented upload is aborted by the client at once)."""
        req = struct.pack("<BHB4x", 0x40, index, sub)
        for attempt in (1, 2):
            try:
                resp = node.sdo.request_response(req)
                break
            except SdoAbortedError as e:
                if e.code in (0x06020000, 0x06090011):
                    return False, e.code
                return True, e.code
            except SdoCommunicationError:
                if attempt == 2:
                    raise Abort("0x%04X:%02X: no SDO answer, twice" % (index, sub))
        if struct.unpack_from("<HB", resp, 1) != (index, sub):
            raise Abort("0x%04X:%02X answered with %s (another transfer's answer?)" % (index, sub, resp.hex()))
        if resp[0] & 0xE0 == 0x40 and not resp[0] & 0x02:
            # segmented: abort it ourselves (0x08000000), no answer expected
            self.net.send_message(0x600 + node.id, struct.pack("<BHBL", 0x80, index, sub, 0x08000000))
        return True, resp[0]

    def eds(self):
        od = canopen.import_od(self.eds_path, node_id=self.ids[0])
        node = self.nodes[0]
        check(0x6041 in od and 0x1A03 in od and 0x60FF in od,
              "canopen.import_od(omnisim.eds): %d objects, 0x6041, 0x60FF, 0x1A03 there" % len(od))
        # What the EDS lists: each entry answers with its type's length.
        entries = []
        for index in od:
            obj = od[index]
            if isinstance(obj, canopen.objectdictionary.ODVariable):
                entries.append(obj)
            else:
                entries.extend(obj[s] for s in obj)
        wrong = []
        for var in entries:
            ans = self.raw_upload(node, var.index, var.subindex)
            where = "0x%04X:%02X %s" % (var.index, var.subindex, var.name)
            if var.access_type == "wo":
                if ans != ("abort", 0x06010001):
                    wrong.append("%s (write-only): %r" % (where, ans))
                continue
            if ans[0] != "data":
                wrong.append("%s: %r" % (where, ans))
                continue
            data, size = ans[1], ans[2]
            if var.fixed_size:
                if size != len(var) // 8 or len(data) != len(var) // 8:
                    wrong.append("%s: %d bytes (size indicated %s), type 0x%02X wants %d"
                                 % (where, len(data), size, var.data_type, len(var) // 8))
                    continue
                value = var.decode_raw(data)
            else:
                value = data.decode("ascii", "replace")
            # Communication parameters: after reset communication, the EDS default
            # (with $NODEID resolved) is what the drive holds.
            default = var.default
            if (0x1000 <= var.index <= 0x1FFF and default is not None and var.index != 0x1001
                    and var.index != 0x1017 and value != default):
                wrong.append("%s: %r, the EDS default is %r" % (where, value, default))
        check(not wrong, "node %d: all %d entries of the EDS answer with their type's length "
              "(and their default): %s" % (node.id, len(entries), "; ".join(wrong[:8]) or "yes"))
        # What the drive answers: nothing missing from the EDS. Over TCP only:
        # 16000 uploads take minutes on the VM's emulated CPU, and the
        # dictionary does not depend on the transport.
        if self.args.transport != "tcp":
            print("eds: the scan of the index ranges runs over TCP only")
            return self.eds_other_nodes()
        t0 = time.monotonic()
        ranges = list(range(0x1000, 0x2000)) + list(range(0x6000, 0x6800))
        found, missing, asked = [], [], 0
        for index in ranges:
            there, how = self.exists_answer(node, index, 0)
            asked += 1
            # anything but 0x06020000 says the index is there (0x06090011 at sub 0
            # would be a record without its count, still an index that exists)
            if there or how == 0x06090011:
                found.append(index)
        for index in found:
            if index not in od:
                missing.append("0x%04X" % index)
                continue
            for sub in range(0, 256):
                there, how = self.exists_answer(node, index, sub)
                asked += 1
                if not there:
                    continue
                obj = od[index]
                listed = (sub == 0) if isinstance(obj, canopen.objectdictionary.ODVariable) \
                    else sub in obj.subindices
                if not listed:
                    missing.append("0x%04X:%02X (%s)" % (index, sub, how))
        ours = sorted(i for i in od if 0x1000 <= i <= 0x1FFF or 0x6000 <= i <= 0x67FF)
        check(not missing and found == ours,
              "node %d: scan of 0x1000-0x1FFF and 0x6000-0x67FF (%d uploads, %.1f s): %d indices "
              "answer, the EDS lists %d there; not in the EDS: %s"
              % (node.id, asked, time.monotonic() - t0, len(found), len(ours),
                 ", ".join(missing[:10]) or "none"))
        self.eds_other_nodes()

    def eds_other_nodes(self):
        """The node-relative entries of the other nodes."""
        for node in self.nodes[1:]:
            cob = node.sdo[0x1800][1].raw & 0x7FF
            serial = node.sdo[0x1018][4].raw
            check(cob == 0x180 + node.id and serial == node.id,
                  "node %d: TPDO1 COB-ID 0x%X, serial %d ($NODEID)" % (node.id, cob, serial))

    # -- sdo --------------------------------------------------------------------
    def sdo(self):
        node = self.nodes[0]
        t0 = time.monotonic()
        name = node.sdo[0x1008].raw
        fr = [d for _, _, d, _ in self.rec.since(t0, 0x580 + node.id)]
        default = node.object_dictionary[0x1008].default
        check(isinstance(name, str) and len(name) > 4 and fr and fr[0][0] == 0x41
              and len(fr) == 1 + (len(name) + 6) // 7 and (default is None or name == default),
              "0x1008 device name %r: segmented upload (initiate answer 0x%02X, %d segments)"
              % (name, fr[0][0] if fr else 0, len(fr) - 1))
        check(node.sdo[0x1000].raw == 0x00020192, "0x1000 device type 0x%08X" % node.sdo[0x1000].raw)
        expect_abort(lambda: node.sdo.upload(0x5000, 0), 0x06020000, "upload 0x5000:00 (no object)")
        expect_abort(lambda: node.sdo.upload(0x1018, 0x11), 0x06090011, "upload 0x1018:11 (no sub-index)")
        expect_abort(lambda: node.sdo.download(0x1000, 0, b"\x00\x00\x00\x00"), 0x06010002,
                     "download 0x1000 (read-only)")
        expect_abort(lambda: node.sdo.download(0x6040, 0, b"\x06\x00\x00\x00"), 0x06070010,
                     "download 4 bytes to 0x6040 (UNSIGNED16)")
        expect_abort(lambda: node.sdo.download(0x6060, 0, b"\x01"), 0x06090030,
                     "download 0x6060 = 1 (profile position, not supported)")
        expect_abort(lambda: node.sdo.request_response(b"\xe0\x00\x10\x00\x00\x00\x00\x00"),
                     0x05040001, "command specifier 7 (no such command)")
        check(node.sdo[0x1000].raw == 0x00020192, "the server answers normally after the aborts")

    # -- setup ------------------------------------------------------------------
    def setup(self):
        want_t = {1: [0x6041], 2: [0x6041, 0x6061], 3: [0x6041, 0x6064], 4: [0x6041, 0x606C]}
        want_r = {1: [0x6040], 2: [0x6040, 0x6060], 3: [0x6040, 0x6071], 4: [0x6040, 0x60FF]}
        for node in self.nodes:
            if node.nmt.state not in ("PRE-OPERATIONAL", "OPERATIONAL"):
                node.nmt.wait_for_heartbeat(1.0)  # python canopen asserts on the NMT state
            t0 = time.monotonic()
            node.setup_402_state_machine()
            reqs = len(self.rec.since(t0, 0x580 + node.id))
            got_t = {k: [v.index for v in node.tpdo[k]] for k in range(1, 5)}
            got_r = {k: [v.index for v in node.rpdo[k]] for k in range(1, 5)}
            cobs = [node.tpdo[k].cob_id for k in range(1, 5)] + [node.rpdo[k].cob_id for k in range(1, 5)]
            want_cobs = [b + node.id for b in (0x180, 0x280, 0x380, 0x480, 0x200, 0x300, 0x400, 0x500)]
            types = [node.tpdo[k].trans_type for k in range(1, 5)]
            timers = [node.tpdo[k].event_timer for k in range(1, 5)]
            enabled = all(node.tpdo[k].enabled and node.rpdo[k].enabled for k in range(1, 5))
            check(got_t == want_t and got_r == want_r and cobs == want_cobs and enabled
                  and types == [255] * 4 and timers == [10] * 4,
                  "node %d: setup_402_state_machine() read the factory PDOs (%d SDO answers, %.2f s): "
                  "TPDOs %s types %s timers %s, RPDOs %s"
                  % (node.id, reqs, time.monotonic() - t0,
                     {k: ["%04X" % i for i in v] for k, v in got_t.items()}, types, timers,
                     {k: ["%04X" % i for i in v] for k, v in got_r.items()}))
        if self.event_ms != 10:
            # also an inhibit time as long: a moving wheel's TPDO3 and TPDO4
            # change every step and would go out at 1 kHz (set while the PDO
            # is disabled, as CiA 301 wants)
            for node in self.nodes:
                for k in range(4):
                    cob = node.sdo[0x1800 + k][1].raw
                    node.sdo[0x1800 + k][1].raw = cob | 0x80000000
                    node.sdo[0x1800 + k][3].raw = self.event_ms * 10  # 100 us units
                    node.sdo[0x1800 + k][1].raw = cob
                    node.sdo[0x1800 + k][5].raw = self.event_ms
                    # and in python canopen's copy, which pdo.save() writes back
                    node.tpdo[k + 1].event_timer = self.event_ms
                    node.tpdo[k + 1].inhibit_time = self.event_ms * 10
                node.sdo[0x1017].raw = self.hb_ms
        t0 = time.monotonic()
        self.net.nmt.state = "OPERATIONAL"
        window = max(0.3, 8 * self.event_ms / 1000.0)
        time.sleep(window + 0.05)
        rate = 1000.0 / self.event_ms
        for node in self.nodes:
            hb = [d for _, _, d, _ in self.rec.since(t0 + 0.01, 0x700 + node.id)]
            tp = [self.rec.since(t0 + 0.05, cob + node.id) for cob in (0x180, 0x280, 0x380, 0x480)]
            rates = [len(f) / window for f in tp]
            check(hb and set(hb) == {b"\x05"} and all(0.6 * rate < r < 1.4 * rate for r in rates),
                  "node %d: NMT start: heartbeat %s, TPDO1-4 at %s frames/s (event timer %d ms)"
                  % (node.id, " ".join(sorted(set(d.hex() for d in hb))),
                     " ".join("%.0f" % r for r in rates), self.event_ms))

    # -- enable -----------------------------------------------------------------
    def enable(self):
        for node in self.nodes:
            sup = {m: node.is_op_mode_supported(m) for m in
                   ("PROFILED VELOCITY", "CYCLIC SYNCHRONOUS VELOCITY", "CYCLIC SYNCHRONOUS TORQUE",
                    "PROFILED POSITION", "HOMING", "CYCLIC SYNCHRONOUS POSITION")}
            check(list(sup.values()) == [True, True, True, False, False, False]
                  and node.sdo[0x6502].raw == 0x304,
                  "node %d: 0x6502 = 0x%X: is_op_mode_supported %s" % (node.id, node.sdo[0x6502].raw, sup))
            set_mode(node, "PROFILED VELOCITY")
            check(node.op_mode == "PROFILED VELOCITY" and node.sdo[0x6061].raw == 3,
                  "node %d: op_mode = 'PROFILED VELOCITY' reads back %r, 0x6061 = %d"
                  % (node.id, node.op_mode, node.sdo[0x6061].raw))
            t0 = time.monotonic()
            try:
                node.state = "OPERATION ENABLED"
            except RuntimeError as e:
                bad("node %d: state = 'OPERATION ENABLED': %s (statusword 0x%04X)" % (node.id, e, node.statusword))
                continue
            sw = node.sdo[0x6041].raw
            check(node.state == "OPERATION ENABLED" and sw & 0x6F == 0x27 and sw & 0x200,
                  "node %d: state = 'OPERATION ENABLED' in %.0f ms, statusword 0x%04X (remote bit 9 %s)"
                  % (node.id, (time.monotonic() - t0) * 1e3, sw, "set" if sw & 0x200 else "clear"))

    # -- velocity helpers ---------------------------------------------------------
    def tol(self, v):
        return self.count_rpm + 0.01 * abs(v)

    def tpdo_age(self):
        """The simulated seconds a TPDO's value may be behind an SDO read."""
        return max(0.1, self.speed * (self.event_ms / 1000.0 + self.lag) + 0.05)

    def sim(self, seconds):
        """The wall time that seconds of simulated time take."""
        return seconds / self.speed

    def settle_time(self, v_from, v_to):
        acc = min(n.sdo[0x6083].raw for n in self.nodes) or 1
        return self.sim(abs(v_to - v_from) / acc + 0.6)

    def velocities_track(self, v, how, via_tpdo=True):
        for node in self.nodes:
            by_sdo = node.sdo[0x606C].raw
            by_tpdo = tpdo_value(node, 0x606C) if via_tpdo else None
            sw = node.statusword
            good = abs(by_sdo - v) <= self.tol(v) and (by_tpdo is None or abs(by_tpdo - v) <= self.tol(v))
            check(good, "node %d %s: 0x606C by TPDO4 %s rpm, by SDO %d rpm, target %d rpm (+-%.0f), "
                  "statusword 0x%04X" % (node.id, how, by_tpdo, by_sdo, v, self.tol(v), sw))

    # -- pv -----------------------------------------------------------------------
    def pv(self):
        v = 1000
        for node in self.nodes:
            send_rpdo(node, 4, v60FF=v)
        time.sleep(0.05)
        for node in self.nodes:
            check(node.sdo[0x60FF].raw == v, "node %d: 0x60FF = %d by RPDO4, read back by SDO" % (node.id, v))
        time.sleep(self.settle_time(0, v))
        self.velocities_track(v, "PV after the ramp (set-point by RPDO)")
        for node in self.nodes:
            sw = tpdo_value(node, 0x6041)
            check(sw & 0x400, "node %d: target reached (bit 10) in statusword 0x%04X by TPDO" % (node.id, sw))
        v2 = -600
        for node in self.nodes:
            node.sdo[0x60FF].raw = v2
        time.sleep(self.settle_time(v, v2))
        self.velocities_track(v2, "PV after the ramp (set-point by SDO)")
        for node in self.nodes:
            send_rpdo(node, 4, v60FF=0)
        time.sleep(self.settle_time(v2, 0))
        self.velocities_track(0, "PV stopped")

    # -- csv ----------------------------------------------------------------------
    def sync(self, on):
        """python canopen's SYNC producer, every 10 ms (CSV and CST need it)."""
        if on and not self.sync_on:
            self.net.sync.start(0.01)
            time.sleep(0.05)
        elif not on and self.sync_on:
            self.net.sync.stop()
        self.sync_on = on

    def csv(self):
        self.sync(True)
        for node in self.nodes:
            set_mode(node, "CYCLIC SYNCHRONOUS VELOCITY")
            check(node.op_mode == "CYCLIC SYNCHRONOUS VELOCITY" and node.sdo[0x6061].raw == 9
                  and node.state == "OPERATION ENABLED",
                  "node %d: op_mode = 'CYCLIC SYNCHRONOUS VELOCITY' reads back %r, state %s"
                  % (node.id, node.op_mode, node.state))
        v = 800
        for node in self.nodes:
            send_rpdo(node, 4, v60FF=v)
        time.sleep(self.sim(0.6))
        self.velocities_track(v, "CSV with SYNC every 10 ms")
        for node in self.nodes:
            send_rpdo(node, 4, v60FF=0)
        time.sleep(self.sim(0.6))
        self.velocities_track(0, "CSV stopped")

    # -- cst ----------------------------------------------------------------------
    def cst(self):
        self.sync(True)
        for node in self.nodes:
            set_mode(node, "CYCLIC SYNCHRONOUS TORQUE")
            check(node.op_mode == "CYCLIC SYNCHRONOUS TORQUE" and node.sdo[0x6061].raw == 10
                  and node.state == "OPERATION ENABLED",
                  "node %d: op_mode = 'CYCLIC SYNCHRONOUS TORQUE' reads back %r, state %s"
                  % (node.id, node.op_mode, node.state))
        t = 50  # per mille of 0x6076
        pos0 = {node.id: tpdo_value(node, 0x6064) for node in self.nodes}
        for node in self.nodes:
            send_rpdo(node, 3, v6071=t)
        # read soon: the freely spinning robot speeds up until the motors'
        # back-EMF leaves too little of the supply for the torque asked
        # (after 0.3 s one wheel gave 29 of 50 per mille, as it should)
        time.sleep(0.05)
        torque = {}
        for node in self.nodes:  # the first reading near the demand (within 0.3 s of sim time)
            end = time.monotonic() + self.sim(0.3)
            while True:
                torque[node.id] = node.sdo[0x6077].raw
                if abs(torque[node.id] - t) <= 2 + 0.02 * t or time.monotonic() > end:
                    break
        time.sleep(0.1)
        for node in self.nodes:
            got = torque[node.id]
            pos = tpdo_value(node, 0x6064)
            check(abs(got - t) <= 2 + 0.02 * t and pos > pos0[node.id],
                  "node %d: CST 0x6071 = %d per mille: 0x6077 = %d, position %d -> %d increments (TPDO3)"
                  % (node.id, t, got, pos0[node.id], pos))
        for node in self.nodes:
            send_rpdo(node, 3, v6071=0)
        time.sleep(0.05)
        for node in self.nodes:
            got = node.sdo[0x6077].raw
            check(abs(got) <= 2, "node %d: CST 0x6071 = 0: 0x6077 = %d" % (node.id, got))
        # back to PV, standing
        for node in self.nodes:
            send_rpdo(node, 4, v60FF=0)
            set_mode(node, "PROFILED VELOCITY")
            check(node.op_mode == "PROFILED VELOCITY" and node.state == "OPERATION ENABLED",
                  "node %d: back to 'PROFILED VELOCITY', state %s" % (node.id, node.state))
        self.sync(False)
        time.sleep(self.sim(1.0))

    # -- remap --------------------------------------------------------------------
    def remap(self):
        node = self.nodes[0]
        tp = node.tpdo
        # too long: 16 + 32 + 32 bits
        tp[4].clear()
        for i in (0x6041, 0x606C, 0x6064):
            tp[4].add_variable(i)
        expect_abort(tp.save, 0x06040042, "pdo.save() of TPDO4 = 6041 + 606C + 6064 (80 bits)")
        tp[4].clear()
        tp[4].add_variable(0x1008)
        expect_abort(tp.save, 0x06040041, "pdo.save() of TPDO4 = 1008 (not mappable)")
        tp[4].clear()
        tp[4].add_variable(0x6064)
        tp[4].add_variable(0x606C)
        t0 = time.monotonic()
        try:
            tp.save()
        except (SdoAbortedError, SdoCommunicationError) as e:
            bad("pdo.save() of TPDO4 = 6064 + 606C: %s" % e)
            return
        ok("pdo.save() of TPDO4 = 6064 + 606C (64 bits) in %.0f ms" % ((time.monotonic() - t0) * 1e3))
        m = [node.sdo[0x1A03][s].raw for s in range(0, 3)]
        check(m == [2, 0x60640020, 0x606C0020], "0x1A03 reads back %s" % ["0x%X" % x for x in m])
        # the new layout on the bus
        send_rpdo(node, 4, v60FF=300)
        time.sleep(self.settle_time(0, 300))
        t1 = time.monotonic()
        time.sleep(max(0.1, 2.5 * self.event_ms / 1000.0 + self.lag))
        fr = self.rec.since(t1, 0x480 + node.id)
        lens = set(len(d) for _, _, d, _ in fr)
        last = struct.unpack("<ii", fr[-1][2]) if fr and len(fr[-1][2]) == 8 else None
        pos_sdo = node.sdo[0x6064].raw
        vel = tpdo_value(node, 0x606C)
        check(lens == {8} and last is not None and abs(last[1] - 300) <= self.tol(300)
              and abs(pos_sdo - last[0]) < self.tpdo_age() * 300 / 60 * self.sc["encoder.cpr"]
              and abs(vel - 300) <= self.tol(300),
              "TPDO4 with the new layout: %d frames of %s bytes, last (position, velocity) %s, "
              "python canopen's 0x606C %d, 0x6064 by SDO %d" % (len(fr), lens, last, vel, pos_sdo))
        # mapping an enabled PDO is refused
        expect_abort(lambda: node.sdo.download(0x1A03, 0, b"\x01"), 0x08000022,
                     "0x1A03:00 written while TPDO4 is enabled")
        send_rpdo(node, 4, v60FF=0)
        time.sleep(self.settle_time(300, 0))

    # -- nmt ----------------------------------------------------------------------
    def nmt(self):
        node, other = self.nodes[0], self.nodes[1]
        t0 = time.monotonic()
        node.nmt.state = "STOPPED"
        time.sleep(max(0.45, 1.5 * self.hb_ms / 1000.0 + self.lag))
        pdos = [f for cob in (0x180, 0x280, 0x380, 0x480) for f in self.rec.since(t0 + self.lag, cob + node.id)]
        others = [f for cob in (0x180, 0x280) for f in self.rec.since(t0 + self.lag, cob + other.id)]
        hb = [d for _, _, d, _ in self.rec.since(t0 + max(0.01, self.lag), 0x700 + node.id)]
        check(not pdos and others and hb and set(hb) == {b"\x04"},
              "node %d stopped: %d PDOs from it (node %d: %d), heartbeat %s"
              % (node.id, len(pdos), other.id, len(others), " ".join(sorted(set(d.hex() for d in hb)))))
        t1 = time.monotonic()
        try:
            node.sdo[0x1000].raw
            bad("node %d stopped: an SDO was answered" % node.id)
        except SdoCommunicationError:
            ok("node %d stopped: no SDO answer (python canopen gave up after %.2f s)"
               % (node.id, time.monotonic() - t1))
        check(node.nmt.state == "STOPPED", "python canopen's NMT state of node %d: %s" % (node.id, node.nmt.state))
        t2 = time.monotonic()
        node.nmt.state = "OPERATIONAL"
        time.sleep(max(0.3, 1.5 * self.hb_ms / 1000.0 + self.lag))
        pdos = self.rec.since(t2 + self.lag, 0x180 + node.id)
        hb = [d for _, _, d, _ in self.rec.since(t2 + max(0.01, self.lag), 0x700 + node.id)]
        try:
            dt = node.sdo[0x1000].raw
        except SdoCommunicationError:
            dt = None
        check(pdos and dt == 0x00020192 and hb and set(hb) == {b"\x05"},
              "node %d started again: %d TPDO1 frames, SDO answers (0x1000 = %s), heartbeat %s"
              % (node.id, len(pdos), dt, " ".join(sorted(set(d.hex() for d in hb)))))
        check(node.state == "OPERATION ENABLED", "node %d after stop/start: state %s" % (node.id, node.state))

    # -- fault --------------------------------------------------------------------
    def fault(self):
        consumer_ms = 250
        for node in self.nodes:
            node.sdo[0x1016][1].raw = (MASTER << 16) | consumer_ms
        task = self.net.send_periodic(0x700 + MASTER, b"\x05", 0.05)
        time.sleep(0.6)
        fine = [n.id for n in self.nodes if n.state == "OPERATION ENABLED" and not n.emcy.active]
        check(fine == self.ids, "master heartbeats every 50 ms, consumer %d ms: no fault (%s enabled)"
              % (consumer_ms, fine))
        t0 = time.monotonic()
        task.stop()
        wait_until(lambda: all(self.rec.since(t0, 0x80 + n) for n in self.ids), 2.0)
        for node in self.nodes:
            fr = self.rec.since(t0, 0x80 + node.id)
            took = fr[0][0] - t0 if fr else float("nan")
            codes = ["0x%04X" % e.code for e in node.emcy.active]
            check(fr and len(fr[0][2]) == 8 and fr[0][2][:2] == b"\x30\x81" and fr[0][2][2] != 0
                  and "0x8130" in codes and 0.5 * consumer_ms < took * 1e3 < consumer_ms + 300 + 1e3 * self.lag,
                  "node %d: EMCY %s %.0f ms after the master's last heartbeat (consumer %d ms), "
                  "python canopen's active EMCYs %s" % (node.id, fr[0][2].hex() if fr else None,
                                                        took * 1e3, consumer_ms, codes))
        for node in self.nodes:
            wait_until(lambda: node.state == "FAULT", 0.5)
            check(node.state == "FAULT" and node.sdo[0x603F].raw == 0x8130 and node.sdo[0x1001].raw != 0,
                  "node %d: state %s, 0x603F = 0x%04X, 0x1001 = 0x%02X"
                  % (node.id, node.state, node.sdo[0x603F].raw, node.sdo[0x1001].raw))
        task = self.net.send_periodic(0x700 + MASTER, b"\x05", 0.05)
        t1 = time.monotonic()
        for node in self.nodes:
            try:
                node.reset_from_fault()
            except RuntimeError as e:
                bad("node %d: reset_from_fault(): %s" % (node.id, e))
        for node in self.nodes:
            resets = [d for _, _, d, _ in self.rec.since(t1, 0x80 + node.id)]
            check(node.state == "OPERATION ENABLED" and node.sdo[0x1001].raw == 0
                  and any(d[:2] == b"\x00\x00" and len(d) == 8 for d in resets),
                  "node %d: reset_from_fault(): state %s, 0x1001 = 0, EMCY 0000 %s"
                  % (node.id, node.state, "sent" if any(d[:2] == b"\x00\x00" for d in resets) else "missing"))
        for node in self.nodes:
            node.sdo[0x1016][1].raw = 0
        task.stop()
        time.sleep(0.5)
        check(all(n.state == "OPERATION ENABLED" for n in self.nodes),
              "consumer off, master heartbeats stopped: no fault")

    # -- reset --------------------------------------------------------------------
    def reset(self):
        node = self.nodes[0]
        t0 = time.monotonic()
        node.nmt.state = "RESET COMMUNICATION"
        time.sleep(0.3 + self.lag)
        boot = [d for t, _, d, _r in self.rec.since(t0, 0x700 + node.id)
                if d == b"\x00" or t > t0 + self.lag]  # (as in bootup)
        m = [node.sdo[0x1A03][s].raw for s in range(0, 3)]
        check(boot[:1] == [b"\x00"] and m == [2, 0x60410010, 0x606C0020],
              "node %d: reset communication: boot-up, 0x1A03 back to %s"
              % (node.id, ["0x%X" % x for x in m]))


# ---- lockstep: CiA 402 in CSV against the omnisim profile ----------------------------


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(x) for x in r] for r in rows[1:]]


def run_serve_lockstep(cli, ini, profile, out_csv, duration, feed, extra=()):
    srv = Server([cli, "serve", ini, "--profile", profile, "--tcp", "127.0.0.1:0", "--clock", "lockstep",
                  "--timeout", "0", "--duration", "%g" % duration, "--csv", out_csv] + list(extra))
    srv.wait_ready()
    try:
        feed(srv.port, srv.proc)
        rc = srv.stop(sig=None, timeout=120)
    finally:
        if srv.proc.poll() is None:
            srv.stop()
    if rc != 0 or not os.path.exists(out_csv):
        raise Abort("serve --profile %s --clock lockstep exited %s, CSV %s:\n%s"
                    % (profile, rc, "written" if os.path.exists(out_csv) else "missing", srv.text()))


def lockstep(args, sc):
    ini = os.path.join(args.root, SCENARIO)
    tmp = tempfile.mkdtemp(prefix="omnisim-cia402-")
    period = sc["can.period"]
    duration = sc["sim.duration"]
    syncs = int(round(duration / period))
    vx, vy, om = 2.0, 0.0, 0.0
    rpm = wheel_rpm(sc, vx, vy, om)

    # A: the omnisim profile, VelocityCmd (2, 0, 0) before the first Sync.
    # Each feed stays connected, reading, until the server stops at the
    # duration: closing with its frames unread would reset the connection and
    # drop SYNCs it has not read yet (then it never reaches the duration).
    def feed_omnisim(port, proc):
        bus = can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="can0")
        try:
            node = int(sc["can.node"])
            bus.send(can.Message(arbitration_id=0x120 + node, is_extended_id=False,
                                 data=struct.pack("<hhh", round(vx * 1e3), round(vy * 1e3), round(om * 1e3))))
            for _ in range(syncs):
                bus.send(can.Message(arbitration_id=0x080, is_extended_id=False, data=b""))
            end = time.monotonic() + 120
            while proc.poll() is None and time.monotonic() < end:
                bus.recv(0.1)
        finally:
            bus.shutdown()
    a_csv = os.path.join(tmp, "omnisim.csv")
    run_serve_lockstep(args.cli, ini, "omnisim", a_csv, duration, feed_omnisim)

    # B: three CiA 402 drives in CSV at the wheel speeds, set up by SDO (no
    # time passes between SYNCs: the drives' event-timer TPDOs do not come, so
    # BaseNode402's TPDO-waiting state machine is not used here), set-points
    # by RPDO4, then the SYNCs.
    unit = {}

    def feed_cia(port, proc):
        net = canopen.Network()
        net.connect(interface="socketcand", host="127.0.0.1", port=port, channel="can0")
        try:
            nodes = []
            for i in range(len(rpm)):
                node = BaseNode402(BASE_NODE + i, os.path.join(args.root, "omnisim.eds"))
                net.add_node(node)
                nodes.append(node)
            for node in nodes:
                node.nmt.state = "PRE-OPERATIONAL"
                node.setup_402_state_machine()
            net.nmt.state = "OPERATIONAL"
            for node, r in zip(nodes, rpm):
                # a finer velocity unit (0x60A9 = 10^-3 rpm, EPOS4's code) if the drive takes it
                scale = 1
                try:
                    node.sdo[0x60A9].raw = 0xFDB44700
                    if node.sdo[0x60A9].raw == 0xFDB44700:
                        scale = 1000
                except SdoAbortedError:
                    pass
                unit[node.id] = scale
                node.sdo[0x6060].raw = 9
                for cw in (0x06, 0x07, 0x0F):
                    node.sdo[0x6040].raw = cw
                sw = node.sdo[0x6041].raw
                if sw & 0x6F != 0x27 or node.sdo[0x6061].raw != 9:
                    raise Abort("node %d not in OPERATION ENABLED / CSV: statusword 0x%04X" % (node.id, sw))
                pdo = node.rpdo[4]
                pdo[0x6040].raw = 0x0F
                pdo[0x60FF].raw = int(round(r * scale))
                pdo.transmit()
            for node, r in zip(nodes, rpm):  # the RPDOs were taken before the first SYNC
                got = node.sdo[0x60FF].raw
                if got != int(round(r * unit[node.id])):
                    raise Abort("node %d: 0x60FF = %d after RPDO4 of %d" % (node.id, got, round(r)))
            for _ in range(syncs):
                net.sync.transmit()
            end = time.monotonic() + 120
            while proc.poll() is None and time.monotonic() < end:
                time.sleep(0.1)  # (python canopen's notifier reads meanwhile)
        finally:
            net.disconnect()
    b_csv = os.path.join(tmp, "cia402.csv")
    run_serve_lockstep(args.cli, ini, "cia402", b_csv, duration, feed_cia, ["--node", str(BASE_NODE)])
    scale = min(unit.values())
    q = [round(r * scale) / scale for r in rpm]

    # C: omnisim run at the quantised wheel speeds (frame = wheels), D: at (2, 0, 0).
    def run(name, sets):
        out = os.path.join(tmp, name)
        cmd = [args.cli, "run", ini, "-o", out, "--no-plots", "--set", "sim.duration=%g" % duration]
        for s in sets:
            cmd += ["--set", s]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, timeout=300)
        return read_csv(os.path.join(out, os.path.basename(ini)[:-4] + ".csv"))
    to_w = [x * 2 * math.pi / 60 / sc["gear.ratio"] for x in q]
    hc, c = run("quantised", ["command.frame=wheels", "command.0=" + " ".join("%.17g" % w for w in to_w)])
    hd, d = run("local", ["command.frame=local", "command.0=%g %g %g" % (vx, vy, om)])
    ha, a = read_csv(a_csv)
    hb, b = read_csv(b_csv)
    print("lockstep: wheel speeds of (2, 0, 0) from the geometry: %s motor rpm, sent as %s (0x60A9 unit "
          "1/%d rpm); %d SYNCs of %g s" % (" ".join("%.3f" % r for r in rpm), " ".join("%g" % x for x in q),
                                          scale, syncs, period))
    lockstep_compare(args.cli, ha, a, hb, b, hc, c, hd, d)


def lockstep_compare(cli, ha, a, hb, b, hc, c, hd, d):
    """The tolerance of CiA 402 (B) against the omnisim profile (A), per column:
    twice what the set-point quantisation alone changes in `omnisim run`
    (C, at the quantised wheel speeds, against D, at the exact ones), plus 1e-9
    of the column's range. Whole rpm at the motor is 0.5 rpm at most off,
    1.3e-4 of paper_fig5's 3970 rpm, which moves the pose by 1e-4 m; the forces
    and currents, on the steep friction curve during the slip, by up to a few N
    and A for a millisecond, so a fixed tolerance would be either too loose for
    the pose or too tight for them. B must also equal C closely (1e-6 of the
    range): the drive runs the scenario's own speed controller on the set-point
    it was given. In the fixed-point build only as closely as the quantisation's
    effect (exact): the drive computes its set-point from whole rpm in Q32.32,
    the scenario's decimal is rounded to it, and the last bits' difference
    lets the encoder-quantised speed loops drift apart (as the fixed build's
    golden comparisons show, docs/numeric.md)."""
    fixed = "(fixed model)" in subprocess.run([cli, "--version"], capture_output=True,
                                               text=True).stdout
    ok_cols = check(ha == hb == hc == hd, "the four CSVs have the same columns (%d)" % len(ha))
    if not ok_cols:
        return
    n = min(len(a), len(b), len(c), len(d))
    check(len(a) == len(b) == len(c) == len(d),
          "rows: omnisim profile %d, cia402 %d, run %d / %d" % (len(a), len(b), len(c), len(d)))
    check(all(abs(x[0] - y[0]) < 1e-9 for x, y in zip(a[:n], b[:n])), "same time column")
    worst_ad = max(abs(x[j] - y[j]) for x, y in zip(a[:n], d[:n]) for j in range(len(ha)))
    check(worst_ad < 1e-6, "serve --profile omnisim lockstep CSV = omnisim run (max difference %.3g)" % worst_ad)
    lines, fails_ab, fails_bc = [], [], []
    for j, name in enumerate(ha):
        rng = max(abs(x[j]) for x in d[:n]) or 1.0
        quant = max(abs(x[j] - y[j]) for x, y in zip(c[:n], d[:n]))
        tol = 2 * quant + 1e-9 * rng
        ab = max(abs(x[j] - y[j]) for x, y in zip(a[:n], b[:n]))
        bc = max(abs(x[j] - y[j]) for x, y in zip(b[:n], c[:n]))
        lines.append("%-9s |cia402 - omnisim| %.3g (tolerance %.3g), |cia402 - run quantised| %.3g"
                     % (name, ab, tol, bc))
        if ab > tol:
            fails_ab.append(name)
        if bc > (tol if fixed else 1e-6 * rng + 1e-12):
            fails_bc.append(name)
    print("lockstep, column by column:\n  " + "\n  ".join(lines))
    fa, fb = a[n - 1], b[n - 1]
    print("lockstep, at t = %g s: omnisim profile x %.6f y %.6f heading %.6f vx %.6f; "
          "cia402 x %.6f y %.6f heading %.6f vx %.6f"
          % (fa[0], fa[1], fa[2], fa[3], fa[4], fb[1], fb[2], fb[3], fb[4]))
    check(not fails_ab, "three CiA 402 drives in CSV move the robot as VelocityCmd (2, 0, 0) does, within "
          "twice the quantisation's own effect: %s" % (", ".join(fails_ab) or "every column"))
    check(not fails_bc, "the CiA 402 run equals omnisim run at the quantised wheel speeds (%s): %s"
          % ("fixed point: within the quantisation's effect" if fixed else "1e-6 of range",
             ", ".join(fails_bc) or "every column"))


# ---- main -------------------------------------------------------------------------------


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("cli")
    p.add_argument("root")
    p.add_argument("transport", choices=["tcp", "vcan"])
    p.add_argument("--only", default="", help="comma-separated checks (default: all)")
    args = p.parse_args()
    args.cli = os.path.abspath(args.cli)
    args.root = os.path.abspath(args.root)
    os.chdir(args.root)
    logging.basicConfig(level=logging.ERROR, format="python canopen: %(message)s")
    only = [c for c in args.only.split(",") if c] or CHECKS
    unknown = set(only) - set(CHECKS)
    if unknown:
        p.error("unknown checks: %s (known: %s)" % (", ".join(sorted(unknown)), ", ".join(CHECKS)))
    if not os.path.exists(os.path.join(args.root, "omnisim.eds")):
        print("FAIL: no omnisim.eds in %s" % args.root)
        return 1
    if args.transport == "vcan" and not os.path.isdir("/sys/class/net/vcan0"):
        print("SKIP: no vcan0 here (run inside tests/vcan/vm-run)")
        return 77
    print("python canopen %s, python-can %s, %s" % (canopen.__version__, can.__version__, args.transport))
    sc = scenario_values(args.cli, os.path.join(args.root, SCENARIO))
    t_all = time.monotonic()
    live = [c for c in only if c != "lockstep"]
    if live:
        s = Session(args, sc)
        try:
            s.start()
            for name in live:
                t0 = time.monotonic()
                try:
                    getattr(s, name)()
                except Abort as e:
                    bad("%s: %s" % (name, e))
                except (SdoAbortedError, SdoCommunicationError, RuntimeError, AssertionError, KeyError,
                        can.CanError) as e:
                    bad("%s: %s: %s" % (name, type(e).__name__, e))
                print("  (%s: %.1f s)" % (name, time.monotonic() - t0), flush=True)
        except (Abort, can.CanError, OSError) as e:
            bad("%s: %s" % (type(e).__name__, e))
        finally:
            s.stop()
    if "lockstep" in only:
        if args.transport != "tcp":
            print("lockstep: over TCP only (the comparison does not depend on the transport)")
        else:
            try:
                lockstep(args, sc)
            except (Abort, subprocess.CalledProcessError, SdoAbortedError, SdoCommunicationError,
                    RuntimeError) as e:
                bad("lockstep: %s" % e)
    print("%s: cia402 over %s with python canopen %s, %d failure(s), %.1f s"
          % ("FAIL" if failures else "PASS", args.transport, canopen.__version__, len(failures),
             time.monotonic() - t_all))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
