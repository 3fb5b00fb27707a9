#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Makes scenarios/carpet_drive-log.csv, the log of the README's `omnisim fit` example.

The drive of scenarios/carpet_drive.ini, run by omnisim with other values than the file's (a
carpet with mu_max 0.30 and k 150 s/m, 48 N on wheel 2, a 0.35 ohm motor), logged as a robot's
software would: a row every 5 to 25 ms, none for 0.4 s in the middle (a dropped link), a cell
missing now and then, each value with gaussian noise of the sigma below.

Usage: scripts/fit-example-log.py OMNISIM [OUT.csv]
"""
import csv
import os
import random
import subprocess
import sys
import tempfile

TRUTH = {"friction.mu_max": "0.3", "friction.k": "150", "wheel.2.normal": "48", "motor.resistance": "0.35"}
SIGMA = {"x": 0.002, "y": 0.002, "heading": 0.003, "vx": 0.01, "vy": 0.01, "omega": 0.02,
         "w1": 0.2, "w2": 0.2, "w3": 0.2, "current1": 0.05, "current2": 0.05, "current3": 0.05}


def main():
    omnisim = sys.argv[1]
    out = sys.argv[2] if len(sys.argv) > 2 else "scenarios/carpet_drive-log.csv"
    rng = random.Random(2026)
    with tempfile.TemporaryDirectory() as tmp:
        args = [omnisim, "run", "scenarios/carpet_drive.ini", "-o", tmp, "--no-plots", "--set", "output.interval=0.001"]
        for key, value in TRUTH.items():
            args += ["--set", f"{key}={value}"]
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
        with open(os.path.join(tmp, "carpet_drive.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
    with open(out, "w", newline="") as f:
        f.write("t," + ",".join(SIGMA) + "\n")
        i = 0
        while i < len(rows):
            t = float(rows[i]["t"])
            if not 1.8 < t < 2.2:
                cells = ["" if rng.random() < 0.05 else "%.6g" % (float(rows[i][c]) + rng.gauss(0.0, s))
                         for c, s in SIGMA.items()]
                f.write("%.3f," % t + ",".join(cells) + "\n")
            i += rng.randint(5, 25)


if __name__ == "__main__":
    main()
