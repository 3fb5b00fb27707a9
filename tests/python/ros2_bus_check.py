#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""docs/examples/ros2_canopen/bus.yml through Lely's dcfgen (PyPI dcf-tools) as
ros2_canopen builds it, and what dcfgen generates sent to
`omnisim serve --profile cia402` as a Lely master boots its slaves.

usage: ros2_bus_check.py OMNISIM ROOT

  doc        docs/cia402.md shows the file's YAML unchanged
  dcfgen     ros2_canopen's cogen_dcf step: `defaults` merged into each node,
             @BUS_CONFIG_PATH@ replaced, then `dcfgen -v -d OUT -rS bus.yml` in
             the directory that holds bus.yml and omnisim.eds; exit 0, no
             warning, and the EDS passes dcfgen's lint (no -S needed); one
             concise DCF (NAME.bin) per node, the master's DCF names them
             (0x1F22) and expects the drives' identity (0x1F84, 0x1F86, 0x1F87)
  boot       serve (realtime clock, nodes 1-3, the master's heartbeat on the
             bus): NMT reset node, the boot-up; the identity the master checks
             read from each drive; every SDO write of its concise DCF
             downloaded in order, none aborted; the last value written to each
             object read back; then NMT start
  pdo        on the master's SYNC the TPDOs that dcfgen configured arrive with
             their mapped layout (TPDO1: 0x6041 + 0x6061, TPDO2: 0x6064 +
             0x606C) and TPDO3 and 4 stay off; the RPDOs (RPDO1: 0x6040 +
             0x6060, RPDO2: 0x60FF) enable the drive in CSV and turn the wheel

Exit 0 pass, 1 fail, 77 skip (no python canopen or dcf-tools), with a reason
on stdout.
"""
import argparse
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
    import canopen
    import yaml
    from canopen.sdo import SdoAbortedError, SdoCommunicationError
except ImportError as e:
    print("SKIP: python canopen, python-can or PyYAML is not installed for %s (%s)" % (sys.executable, e))
    sys.exit(77)

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, here)
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
from cia402_client import Abort, Recorder, Server, bad, check, failures, scenario_values  # noqa: E402

SCENARIO = "scenarios/paper_fig5.ini"
BUS_YML = "docs/examples/ros2_canopen/bus.yml"
DOC = "docs/cia402.md"


def dcfgen_tool(name):
    """dcfgen or dcfchk beside this python (the venv's bin)."""
    path = os.path.join(os.path.dirname(sys.executable), name)
    return path if os.access(path, os.X_OK) else shutil.which(name)


# ---- doc ---------------------------------------------------------------------------


def yaml_in_doc(root):
    """The YAML block of the section "From ros2_canopen" of docs/cia402.md."""
    text = open(os.path.join(root, DOC), encoding="utf-8").read()
    sec = text.split("\n## From ros2_canopen\n", 1)
    if len(sec) != 2:
        raise Abort("%s has no section \"From ros2_canopen\"" % DOC)
    m = re.search(r"\n```yaml\n(.*?\n)```\n", sec[1].split("\n## ", 1)[0], re.S)
    if not m:
        raise Abort("%s: no ```yaml block in \"From ros2_canopen\"" % DOC)
    return m.group(1)


def check_doc(root):
    shown = yaml_in_doc(root)
    with open(os.path.join(root, BUS_YML), encoding="utf-8") as f:
        shipped = f.read()
    check(shown == shipped, "%s shows %s unchanged" % (DOC, BUS_YML))


# ---- dcfgen ------------------------------------------------------------------------


def cogen(src, dst, bus_config_path):
    """ros2_canopen's preprocessing (lely_core_libraries' cogen, then the sed
    of cogen_dcf): every entry of `defaults` set in each node, the nodes at top
    level beside options and master, @BUS_CONFIG_PATH@ replaced."""
    with open(src, encoding="utf-8") as f:
        cfg = yaml.load(f, yaml.FullLoader)
    out = {"options": cfg.get("options", {}), "master": cfg["master"]}
    for name, node in cfg["nodes"].items():
        node = dict(node)
        node.update(cfg.get("defaults", {}))  # cogen: the defaults win
        out[name] = node
    text = yaml.dump(out).replace("@BUS_CONFIG_PATH@", bus_config_path)
    with open(dst, "w", encoding="utf-8") as f:
        f.write(text)
    return out


def read_bin(path):
    """A concise DCF: UNSIGNED32 count, then (index u16, sub u8, size u32, data)."""
    blob = open(path, "rb").read()
    (n,), pos, sdo = struct.unpack_from("<L", blob), 4, []
    for _ in range(n):
        index, sub, size = struct.unpack_from("<HBL", blob, pos)
        pos += 7
        sdo.append((index, sub, blob[pos:pos + size]))
        pos += size
    if pos != len(blob):
        raise Abort("%s: %d bytes after the %d SDO writes" % (path, len(blob) - pos, n))
    return sdo


def read_dcf(path):
    """The master's DCF: section name (upper case) -> {key: value}."""
    sections, cur = {}, None
    for line in open(path, encoding="utf-8"):
        line = line.strip()
        if line.startswith("[") and line.endswith("]"):
            cur = sections.setdefault(line[1:-1].upper(), {})
        elif cur is not None and "=" in line and not line.startswith(";"):
            k, v = line.split("=", 1)
            cur[k.strip()] = v.strip()
    return sections


def compact(sections, index):
    """A CompactSubObj array of the master's DCF, [IDXValue]: sub -> value."""
    vals = sections.get("%04XVALUE" % index, {})
    return {int(k, 0): int(v, 0) for k, v in vals.items() if k != "NrOfEntries"}


def run_dcfgen(root, work):
    """ros2_canopen's cogen_dcf: returns (nodes {name: node_id}, {name: sdo writes},
    the master's expectations {node_id: {0x1F84: ..}})."""
    gen, chk = dcfgen_tool("dcfgen"), dcfgen_tool("dcfchk")
    if not gen or not chk:
        raise Abort("no dcfgen/dcfchk beside %s (dcf-tools is not installed)" % sys.executable)
    cfgdir = os.path.join(work, "config")
    outdir = os.path.join(work, "out")
    os.makedirs(cfgdir)
    os.makedirs(outdir)
    shutil.copy(os.path.join(root, BUS_YML), os.path.join(cfgdir, "bus.yml"))
    shutil.copy(os.path.join(root, "omnisim.eds"), os.path.join(cfgdir, "omnisim.eds"))
    flat = cogen(os.path.join(cfgdir, "bus.yml"), os.path.join(outdir, "bus.yml"), outdir)
    nodes = {k: int(v["node_id"]) for k, v in flat.items() if k not in ("options", "master")}

    r = subprocess.run([chk, "-n", str(min(nodes.values())), "omnisim.eds"], cwd=cfgdir,
                       capture_output=True, text=True, timeout=60)
    check(r.returncode == 0 and not r.stdout.strip() and not r.stderr.strip(),
          "dcfchk (dcf-tools' lint) accepts omnisim.eds%s"
          % ("" if r.returncode == 0 else ": exit %d\n%s%s" % (r.returncode, r.stdout, r.stderr)))

    r = subprocess.run([gen, "-v", "-d", outdir, "-rS", os.path.join(outdir, "bus.yml")],
                       cwd=cfgdir, capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        raise Abort("dcfgen -v -d OUT -rS bus.yml: exit %d\n%s%s" % (r.returncode, r.stdout, r.stderr))
    check(not r.stderr.strip(), "dcfgen -rS on bus.yml: exit 0, no warning%s"
          % ("" if not r.stderr.strip() else ":\n" + r.stderr))
    verbose = [l for l in r.stdout.splitlines() if ": writing " in l]

    writes = {}
    for name, node_id in nodes.items():
        path = os.path.join(outdir, name + ".bin")
        if not os.path.exists(path):
            raise Abort("dcfgen wrote no %s.bin" % name)
        writes[name] = read_bin(path)
        said = sum(1 for l in verbose if l.startswith(name + ": "))
        check(said == len(writes[name]),
              "%s (node %d): %d SDO writes in %s.bin, as dcfgen -v lists them"
              % (name, node_id, len(writes[name]), name))

    dcf = read_dcf(os.path.join(outdir, "master.dcf"))
    files = {int(k[len("1F22SUB"):], 16): v.get("UploadFile")
             for k, v in dcf.items() if k.startswith("1F22SUB") and k != "1F22SUB0"}
    expect = {n: {} for n in nodes.values()}
    for index in (0x1F84, 0x1F85, 0x1F86, 0x1F87, 0x1F88):
        for n, v in compact(dcf, index).items():
            if n in expect:
                expect[n][index] = v
    mbin = os.path.join(outdir, "master.bin")
    for index, sub, data in (read_bin(mbin) if os.path.exists(mbin) else []):
        if sub in expect and 0x1F84 <= index <= 0x1F88:
            expect[sub][index] = int.from_bytes(data, "little")
    for name, node_id in nodes.items():
        want = os.path.join(outdir, name + ".bin")
        check(files.get(node_id) == want, "master.dcf 0x1F22:%d (the concise DCF it sends) is %s.bin"
              % (node_id, name))
    return nodes, writes, expect


# ---- against the drives ------------------------------------------------------------

IDENTITY = {0x1F84: (0x1000, 0, "device type"), 0x1F85: (0x1018, 1, "vendor-ID"),
            0x1F86: (0x1018, 2, "product code"), 0x1F87: (0x1018, 3, "revision number"),
            0x1F88: (0x1018, 4, "serial number")}


def upload_u(node, index, sub):
    return int.from_bytes(node.sdo.upload(index, sub), "little")


def boot(net, rec, nodes, writes, expect):
    """As a Lely master boots its slaves: NMT reset node, boot-up, identity,
    the concise DCF, NMT start."""
    t0 = time.monotonic()
    net.nmt.send_command(0x81)  # reset node, to all
    ids = sorted(nodes.values())
    got = lambda: [n for n in ids if any(d == b"\x00" for _, _, d, _ in rec.since(t0, 0x700 + n))]
    end = time.monotonic() + 2
    while time.monotonic() < end and got() != ids:
        time.sleep(0.01)
    check(got() == ids, "boot-up of nodes %s after NMT reset node" % ids)

    for name, node_id in sorted(nodes.items(), key=lambda kv: kv[1]):
        node = net.add_node(node_id)  # no object dictionary: raw SDO only
        node.sdo.RESPONSE_TIMEOUT = 1.0
        for index in sorted(expect[node_id]):
            obj, sub, what = IDENTITY[index]
            have = upload_u(node, obj, sub)
            check(have == expect[node_id][index],
                  "node %d: %s 0x%04X:%02X = 0x%08X, as master.dcf expects (0x%04X)"
                  % (node_id, what, obj, sub, have, index))
        refused = []
        t_node = time.monotonic()
        for index, sub, data in writes[name]:
            try:
                node.sdo.download(index, sub, data)
            except SdoAbortedError as e:
                refused.append("0x%04X:%02X = %s: abort 0x%08X (%s)" % (index, sub, data.hex(), e.code, e))
            except SdoCommunicationError as e:
                refused.append("0x%04X:%02X = %s: %s" % (index, sub, data.hex(), e))
        check(not refused, "node %d: all %d SDO writes of %s.bin acknowledged (%.2f s)%s"
              % (node_id, len(writes[name]), name, time.monotonic() - t_node,
                 "" if not refused else "; refused:\n    " + "\n    ".join(refused)))
        last = {}
        for index, sub, data in writes[name]:
            last[(index, sub)] = data
        differ = []
        for (index, sub), data in sorted(last.items()):
            have = node.sdo.upload(index, sub)
            if have != data:
                differ.append("0x%04X:%02X = %s, written %s" % (index, sub, have.hex(), data.hex()))
        check(not differ, "node %d: the %d objects written read back as last written%s"
              % (node_id, len(last), "" if not differ else ":\n    " + "\n    ".join(differ)))
    for node_id in ids:
        net.send_message(0x000, bytes([0x01, node_id]))  # NMT start, node by node


def layout(writes_of_node, map_index):
    """The mapping dcfgen wrote for one PDO: [(index, sub, bits)]."""
    entries, n = {}, 0
    for index, sub, data in writes_of_node:
        if index != map_index:
            continue
        v = int.from_bytes(data, "little")
        if sub == 0:
            n = v
        else:
            entries[sub] = (v >> 16, (v >> 8) & 0xFF, v & 0xFF)
    return [entries[i] for i in range(1, n + 1)]


def pdo(net, rec, nodes, writes, tol):
    ids = sorted(nodes.values())
    by_id = {v: k for k, v in nodes.items()}
    # Synchronous (transmission 1): nothing without a SYNC, one frame per SYNC.
    t0 = time.monotonic()
    time.sleep(0.15)
    quiet = [f for f in rec.since(t0) if 0x180 < f[1] < 0x580]
    check(not quiet, "no TPDO in the %.2f s without SYNC after NMT start (%d frames)"
          % (time.monotonic() - t0, len(quiet)))
    syncs = 30
    t0 = time.monotonic()
    for _ in range(syncs):  # the master's SYNC, sync_period 10000 us
        net.send_message(0x080, b"")
        time.sleep(0.01)
    cobs = [0x80 + 0x100 * k + n for n in ids for k in (1, 2)]
    deadline = time.monotonic() + 2
    while time.monotonic() < deadline and any(len(rec.since(t0, c)) < syncs for c in cobs):
        time.sleep(0.01)
    time.sleep(0.05)
    t1 = time.monotonic()
    for n in ids:
        w = writes[by_id[n]]
        for k in (1, 2):
            cob = 0x80 + 0x100 * k + n
            want = layout(w, 0x1A00 + k - 1)
            size = sum(bits for _, _, bits in want) // 8
            frames = rec.since(t0, cob, t1)
            check(len(frames) == syncs and all(len(d) == size and not rtr for _, _, d, rtr in frames),
                  "node %d: TPDO%d 0x%03X once per SYNC (%d frames, %d SYNCs), %d bytes: %s"
                  % (n, k, cob, len(frames), syncs, size,
                     " + ".join("0x%04X:%02X/%d" % e for e in want)))
        # The mapped values are the drive's: at rest they equal what SDO reads.
        node = net[n]
        d1, d2 = rec.since(t0, 0x180 + n, t1)[-1:], rec.since(t0, 0x280 + n, t1)[-1:]
        if d1 and d2 and len(d1[0][2]) == 3 and len(d2[0][2]) == 8:
            sw, mode = struct.unpack("<HB", d1[0][2])
            pos, vel = struct.unpack("<ll", d2[0][2])
            sdo = (upload_u(node, 0x6041, 0), upload_u(node, 0x6061, 0),
                   struct.unpack("<l", node.sdo.upload(0x6064, 0))[0],
                   struct.unpack("<l", node.sdo.upload(0x606C, 0))[0])
            check((sw, mode, pos, vel) == sdo,
                  "node %d: TPDO1 0x6041 = 0x%04X, 0x6061 = %d, TPDO2 0x6064 = %d, 0x606C = %d, "
                  "as SDO reads them %s" % (n, sw, mode, pos, vel, sdo))
        for k in (3, 4):
            frames = rec.since(t0, 0x80 + 0x100 * k + n, t1)
            check(not frames, "node %d: TPDO%d off (%d frames)" % (n, k, len(frames)))

    def last(cob):
        f = rec.since(t0, cob)
        return f[-1][2] if f else None

    def state(n):
        d = last(0x180 + n)
        return (struct.unpack_from("<HB", d) if d and len(d) == 3 else (None, None))

    # ros2_canopen's cia402 driver: controlword and mode by RPDO1, the target by RPDO2.
    target = 300  # rpm at the motor shaft
    net.sync.start(0.01)
    t2 = time.monotonic()
    for cw in (0x06, 0x07, 0x0F):
        for n in ids:
            net.send_message(0x200 + n, struct.pack("<HB", cw, 9))
        time.sleep(0.05)
    for n in ids:
        net.send_message(0x300 + n, struct.pack("<l", target))

    def closest(n):
        """The TPDO2 velocity nearest the target since it was sent."""
        v = [struct.unpack("<ll", d)[1] for _, _, d, _ in rec.since(t2, 0x280 + n) if len(d) == 8]
        return min(v, key=lambda x: abs(x - target)) if v else None

    near = lambda n: closest(n) is not None and abs(closest(n) - target) <= tol + target / 100
    end = time.monotonic() + 5
    while time.monotonic() < end:
        enabled = [state(n)[0] is not None and state(n)[0] & 0x6F == 0x27 for n in ids]
        if all(enabled) and all(map(near, ids)):
            break
        time.sleep(0.05)
    for n in ids:
        sw, mode = state(n)
        check(sw is not None and sw & 0x6F == 0x27 and mode == 9,
              "node %d: RPDO1 (0x6040 + 0x6060) enables the drive: TPDO1 statusword %s, mode %s"
              % (n, "0x%04X" % sw if sw is not None else None, mode))
        check(near(n), "node %d: RPDO2 0x60FF = %d rpm in CSV: TPDO2 0x606C comes to %s rpm "
              "(within one encoder count per controller period, %g rpm, plus 1 %%)" % (n, target, closest(n), tol))
    for n in ids:
        net.send_message(0x300 + n, struct.pack("<l", 0))
        net.send_message(0x200 + n, struct.pack("<HB", 0x06, 9))
    time.sleep(0.05)
    net.sync.stop()


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("cli")
    p.add_argument("root")
    args = p.parse_args()
    cli, root = os.path.abspath(args.cli), os.path.abspath(args.root)
    t_all = time.monotonic()
    print("python canopen %s, python-can %s" % (canopen.__version__, can.__version__))
    try:
        check_doc(root)
    except Abort as e:
        bad("doc: %s" % e)
    srv = net = None
    with tempfile.TemporaryDirectory(prefix="omnisim-ros2-") as work:
        try:
            nodes, writes, expect = run_dcfgen(root, work)
            print("dcfgen: %s" % ", ".join("%s (node %d) %d SDO writes" % (k, v, len(writes[k]))
                                         for k, v in sorted(nodes.items(), key=lambda kv: kv[1])))
            srv = Server([cli, "serve", os.path.join(root, SCENARIO), "--profile", "cia402",
                          "--node", str(min(nodes.values())), "--clock", "realtime",
                          "--tcp", "127.0.0.1:0"])
            srv.wait_ready()
            net = canopen.Network()
            rec = Recorder()
            net.listeners.append(rec)
            net.connect(interface="socketcand", host="127.0.0.1", port=srv.port, channel="can0")
            # The master's heartbeat (heartbeat_producer: 100), which 0x1016 then watches.
            hb = net.send_periodic(0x700 + 127, b"\x05", 0.1)
            t0 = time.monotonic()
            boot(net, rec, nodes, writes, expect)
            print("  (boot: %.1f s)" % (time.monotonic() - t0), flush=True)
            t0 = time.monotonic()
            # A speed measured over one controller period: one encoder count of rpm.
            sc = scenario_values(cli, os.path.join(root, SCENARIO))
            pdo(net, rec, nodes, writes, 60.0 / (sc["encoder.cpr"] * sc["controller.period"]))
            print("  (pdo: %.1f s)" % (time.monotonic() - t0), flush=True)
            hb.stop()
        except (Abort, SdoAbortedError, SdoCommunicationError, can.CanError, OSError,
                subprocess.TimeoutExpired) as e:
            bad("%s: %s" % (type(e).__name__, e))
        finally:
            if net is not None:
                net.disconnect()
            if srv is not None:
                rc = srv.stop()
                check(rc == 0, "serve --profile cia402 stopped cleanly on SIGTERM (exit %s)" % rc)
                if failures:
                    print("serve said:\n  " + "\n  ".join(srv.lines[-12:]))
    print("%s: ros2_canopen bus.yml through dcfgen, %d failure(s), %.1f s"
          % ("FAIL" if failures else "PASS", len(failures), time.monotonic() - t_all))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
