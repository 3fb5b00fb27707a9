#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Checks that a DBC file and the C codec agree, frame by frame.

usage: dbc_check.py FILE.dbc VECTORS

Each line of VECTORS (written by tests/test_can.c) is
    ID DLC HEX | IN... | OUT...
IN: physical values given to omni_can_pack(), OUT: what omni_can_unpack()
read back from HEX. With every DBC library found (cantools, canmatrix):
the DBC decodes HEX to OUT, encodes OUT to HEX, and encodes IN to HEX within
one count per signal (rounding of exact halves may differ).
Exit 0 when all agree, 1 on a mismatch, 77 if no DBC library is installed.
"""
import sys
import warnings
from decimal import Decimal

warnings.filterwarnings("ignore")


def read_vectors(path):
    out = []
    with open(path) as f:
        for line in f:
            if not line.strip():
                continue
            head, vin, vout = line.split("|")
            fid, dlc, data = head.split()
            out.append((int(fid, 16), int(dlc), bytes.fromhex(data) if data != "-" else b"",
                        [float(v) for v in vin.split()], [float(v) for v in vout.split()]))
    return out


class CantoolsDb:
    name = "cantools"

    def __init__(self, path):
        import cantools
        self.name = "cantools " + cantools.__version__
        self.db = cantools.database.load_file(path)

    def message(self, fid):
        m = self.db.get_message_by_frame_id(fid)
        sigs = sorted(m.signals, key=lambda s: s.start)
        return m.length, [(s.name, float(s.scale)) for s in sigs], m

    def decode(self, m, data):
        d = m.decode(data, decode_choices=False, scaling=True)
        return [float(d[s.name]) for s in sorted(m.signals, key=lambda s: s.start)]

    def encode(self, m, values):
        sigs = sorted(m.signals, key=lambda s: s.start)
        return bytes(m.encode({s.name: v for s, v in zip(sigs, values)}, scaling=True,
                              strict=False))

    def raw(self, m, data):
        d = m.decode(data, decode_choices=False, scaling=False)
        return [int(d[s.name]) for s in sorted(m.signals, key=lambda s: s.start)]


class CanmatrixDb:
    name = "canmatrix"

    def __init__(self, path):
        import contextlib
        import io
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            import canmatrix  # prints the formats it lacks when imported
            import canmatrix.formats
        self.canmatrix = canmatrix
        self.db = canmatrix.formats.loadp_flat(path)

    def message(self, fid):
        fr = self.db.frame_by_id(self.canmatrix.ArbitrationId(fid, extended=False))
        sigs = sorted(fr.signals, key=lambda s: s.start_bit)
        return fr.size, [(s.name, float(s.factor)) for s in sigs], fr

    def decode(self, fr, data):
        d = fr.decode(bytearray(data))
        return [float(d[s.name].phys_value) for s in sorted(fr.signals, key=lambda s: s.start_bit)]

    def encode(self, fr, values):
        sigs = sorted(fr.signals, key=lambda s: s.start_bit)
        raw = {s.name: int(s.phys2raw(Decimal(repr(v)))) for s, v in zip(sigs, values)}
        return bytes(fr.encode(raw))

    def raw(self, fr, data):
        d = fr.decode(bytearray(data))
        return [int(d[s.name].raw_value) for s in sorted(fr.signals, key=lambda s: s.start_bit)]


def check(db, vectors):
    bad = 0
    for fid, dlc, data, vin, vout in vectors:
        length, sigs, m = db.message(fid)
        where = "%s: ID %03X" % (db.name, fid)
        if length != dlc or len(sigs) != len(vout):
            print("FAIL %s: DBC length %d / %d signals, codec %d / %d"
                  % (where, length, len(sigs), dlc, len(vout)))
            bad += 1
            continue
        if not sigs:
            continue
        dec = db.decode(m, data)
        for (name, scale), a, b in zip(sigs, dec, vout):
            if abs(a - b) > scale * 1e-6:
                print("FAIL %s %s: DBC decodes %s to %r, codec %r" % (where, name, data.hex(), a, b))
                bad += 1
        enc = db.encode(m, vout)
        if enc != data:
            print("FAIL %s: DBC encodes %r to %s, codec %s" % (where, vout, enc.hex(), data.hex()))
            bad += 1
        raw_c = db.raw(m, data)
        raw_d = db.raw(m, db.encode(m, vin))
        for (name, _), a, b in zip(sigs, raw_d, raw_c):
            if abs(a - b) > 1:
                print("FAIL %s %s: DBC encodes the input to raw %d, codec %d" % (where, name, a, b))
                bad += 1
        if bad > 20:
            break
    return bad


def main():
    dbc, vec = sys.argv[1], sys.argv[2]
    vectors = read_vectors(vec)
    dbs = []
    for cls in (CantoolsDb, CanmatrixDb):
        try:
            dbs.append(cls(dbc))
        except ImportError:
            pass
    if not dbs:
        print("SKIP: neither cantools nor canmatrix is installed")
        return 77
    bad = 0
    for db in dbs:
        n = check(db, vectors)
        print("%s: %d frames, %d mismatches" % (db.name, len(vectors), n))
        bad += n
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
