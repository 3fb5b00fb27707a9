#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Packs an unpacked FMU folder into NAME.fmu (a zip), the same bytes for the
same files: names sorted, one fixed date, no extra fields, and the file only
in place once whole (written beside it, then renamed).

    fmu-pack.py FOLDER OUT.fmu
"""
import os
import sys
import zipfile

SKIP = {"sources.stamp"}


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: fmu-pack.py FOLDER OUT.fmu")
    folder, out = sys.argv[1], sys.argv[2]
    names = []
    for root, dirs, files in os.walk(folder):
        dirs.sort()
        for name in files:
            path = os.path.join(root, name)
            rel = os.path.relpath(path, folder).replace(os.sep, "/")
            if rel not in SKIP and not rel.endswith(".tmp"):
                names.append(rel)
    names.sort()
    if "modelDescription.xml" not in names:
        sys.exit(f"fmu-pack.py: {folder} has no modelDescription.xml")
    tmp = out + ".tmp"
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for rel in names:
                info = zipfile.ZipInfo(rel, date_time=(1980, 1, 1, 0, 0, 0))
                mode = 0o755 if rel.endswith(".so") else 0o644
                info.external_attr = (0o100000 | mode) << 16
                info.compress_type = zipfile.ZIP_DEFLATED
                with open(os.path.join(folder, rel), "rb") as f:
                    zf.writestr(info, f.read())
        os.replace(tmp, out)
    except OSError as e:
        if os.path.exists(tmp):
            os.remove(tmp)
        sys.exit(f"fmu-pack.py: {out}: {e.strerror}")


if __name__ == "__main__":
    main()
