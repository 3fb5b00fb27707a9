#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""A file as a C array, for the build: `embed.py NAME FILE` writes to standard output
`const unsigned char NAME[]` with the file's bytes (and a NUL after them) and
`const size_t NAME_size`, the byte count without the NUL."""
import sys


def main():
    name, path = sys.argv[1], sys.argv[2]
    data = open(path, "rb").read()
    out = sys.stdout
    out.write("/* Generated from %s by scripts/embed.py: edit that file, not this one. */\n" % path)
    out.write("#include <stddef.h>\n\n")
    out.write("extern const unsigned char %s[];\nextern const size_t %s_size;\n\n" % (name, name))
    out.write("const unsigned char %s[] = {\n" % name)
    for k in range(0, len(data), 16):
        out.write("    " + ", ".join("0x%02x" % b for b in data[k:k + 16]) + ",\n")
    out.write("    0x00};\n\nconst size_t %s_size = %d;\n" % (name, len(data)))


if __name__ == "__main__":
    main()
