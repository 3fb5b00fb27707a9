#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Compares a test firmware's trajectory (mcu/fig5.c's T lines, the values'
bits in hex) with the host CLI's CSV of the same scenario and number type.

usage: mcu-compare.py LABEL NUM FIRMWARE_OUTPUT HOST_CSV    (NUM: float or fixed)

Tolerances (docs/mcu.md). float: pose 1e-4 m and rad, vx and vy 1e-4 m/s, omega
1e-3 rad/s: the host and the target run the same float arithmetic, but their
libm's sinf, cosf and atanf may differ in the last bit, and an encoder count
that lands on the other side of a tick kicks the controller; measured
differences are far smaller. fixed: integer arithmetic, the same on both, so
the runs are bit for bit the same; the tolerance is the CSV's 9 significant
digits, 1e-8 relative.
Prints the trajectory and the largest differences; exits 1 on a mismatch.
"""
import csv
import struct
import sys

NAMES = ["x", "y", "heading", "vx", "vy", "omega"]
TOL = [1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-3]


def value(hexbits, num):
    if num == "fixed":  # Q31.32 in an int64_t
        return struct.unpack(">q", bytes.fromhex(hexbits))[0] / 2.0**32
    if len(hexbits) == 8:
        return struct.unpack(">f", bytes.fromhex(hexbits))[0]
    return struct.unpack(">d", bytes.fromhex(hexbits))[0]


def main():
    label, num, fw_path, csv_path = sys.argv[1:5]
    fw = {}
    lines = open(fw_path).read().splitlines()
    for line in lines:
        f = line.split()
        if f and f[0] == "T":
            fw[int(f[1])] = [value(h, num) for h in f[2:8]]
    if "PASS" not in lines:
        print("FAIL %s: the firmware did not finish (%s)" % (label, lines[-1] if lines else "no output"))
        return 1
    host = {}
    with open(csv_path) as f:
        for row in csv.DictReader(f):
            k = int(round(float(row["t"]) * 1000.0))
            if k % 100 == 0:
                host[k] = [float(row[n]) for n in NAMES]
    if sorted(fw) != sorted(host) or len(fw) != 31:
        print("FAIL %s: firmware samples %d, host samples %d" % (label, len(fw), len(host)))
        return 1
    worst = [0.0] * 6
    print("%s: t(s) x(m) y(m) heading(rad) vx(m/s) vy(m/s) omega(rad/s) on the target" % label)
    for k in sorted(fw):
        print("  %4.1f %s" % (k / 1000.0, " ".join("%11.7f" % v for v in fw[k])))
        for j in range(6):
            diff = abs(fw[k][j] - host[k][j])
            if num == "fixed":  # relative to the printed digits
                diff /= 1e-8 * max(abs(host[k][j]), 1e-3) / TOL[j]
            worst[j] = max(worst[j], diff)
    if num == "fixed":
        print("  largest difference from the host, in units of 1e-8 relative: " +
              ", ".join("%s %.3g" % (n, w / t) for n, w, t in zip(NAMES, worst, TOL)))
    else:
        print("  largest difference from the host: " + ", ".join("%s %.3g" % (n, w) for n, w in zip(NAMES, worst)))
    for line in lines:
        if line.startswith("STEPS"):
            f = line.split()
            print("  instructions per step: mean %s, largest %s (over %s steps)" % (f[2], f[3], f[1]))
    bad = [n for n, w, t in zip(NAMES, worst, TOL) if w > t]
    if bad:
        print("FAIL %s: %s beyond tolerance" % (label, ", ".join(bad)))
        return 1
    print("PASS %s" % label)
    return 0


if __name__ == "__main__":
    sys.exit(main())
