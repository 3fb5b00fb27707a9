#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Worst-case stack use of a function's call tree.

usage: stack-usage.py [--integer-only] OBJDUMP ELF ROOT FILE.ci...

With --integer-only it also fails if ROOT's call tree reaches a floating-point
routine (libgcc's soft-float helpers, libm): the fixed-point build's step
must be integer arithmetic only.

The library's own frames come from GCC's -fcallgraph-info=su (.ci files: each
function's frame and its calls). Functions outside them (libm's sinf, atanf,
libgcc's soft-float and division helpers) come from the linked image's
disassembly: the frame is the sum of every push, vpush and sub sp in the
function's body (an upper bound: shrink-wrapped code pushes on some paths only),
and the calls are its bl instructions. The result is the largest sum of frames along any
path from ROOT; a cycle (recursion) or an indirect call makes the bound unknown
and is reported as an error.
"""
import re
import subprocess
import sys


def parse_ci(paths):
    frames, calls, dynamic = {}, {}, set()
    node = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
    edge = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
    for path in paths:
        for line in open(path):
            m = node.match(line)
            if m:
                title, label = m.groups()
                s = re.search(r"\\n(\d+) bytes \(([^)]*)\)", label)
                if s:
                    frames[title] = int(s.group(1))
                    if s.group(2) != "static":
                        dynamic.add(title)
                continue
            m = edge.match(line)
            if m:
                calls.setdefault(m.group(1), set()).add(m.group(2))
    return frames, calls, dynamic


def parse_elf(objdump, elf):
    """Frames and calls of every function in the image, from its disassembly."""
    text = subprocess.run([objdump, "-d", "--no-show-raw-insn", elf], check=True, capture_output=True,
                          text=True).stdout
    frames, calls, indirect, current = {}, {}, set(), None
    for line in text.splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:$", line)
        if m:
            current = m.group(1)
            frames[current], calls[current] = 0, set()
            continue
        if current is None or "\t" not in line:
            continue
        insn = line.split("\t", 1)[1].strip()
        if True:
            m = re.match(r"(push|stmdb\s+sp!,)\s*\{([^}]*)\}", insn)
            if m:
                frames[current] += 4 * len(expand(m.group(2)))
            m = re.match(r"vpush\s*\{([^}]*)\}", insn)
            if m:
                regs = expand(m.group(1))
                frames[current] += sum(8 if r.startswith("d") else 4 for r in regs)
            m = re.match(r"sub(?:\.w|w)?\s+sp,\s*(?:sp,\s*)?#(\d+)", insn)
            if m:
                frames[current] += int(m.group(1))
            if re.match(r"(sub|add)\S*\s+sp,\s*(sp,\s*)?r\d+", insn):
                indirect.add(current)  # a frame sized at run time
        m = re.match(r"bl\s+[0-9a-f]+ <([^>+]+)>", insn)
        if m:
            calls[current].add(m.group(1))
        elif re.match(r"blx\s+r", insn):
            indirect.add(current)
    return frames, calls, indirect


def expand(regs):
    out = []
    for part in regs.split(","):
        part = part.strip()
        m = re.match(r"([rds])(\d+)-[rds]?(\d+)", part)
        if m:
            out += ["%s%d" % (m.group(1), k) for k in range(int(m.group(2)), int(m.group(3)) + 1)]
        elif part:
            out.append(part)
    return out


FLOATING = re.compile(r"^(__aeabi_(f|d|[fdilu]+2[fd]|[fd]2)|__(add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|un)[sd]f[23]"
                      r"|__(fix|float)|(sin|cos|tan|atan|atan2|sqrt|exp|log|pow|floor|fabs)f?$)")


def main():
    args = sys.argv[1:]
    integer_only = args[:1] == ["--integer-only"]
    if integer_only:
        args = args[1:]
    objdump, elf, root = args[:3]
    frames, calls, dynamic = parse_ci(args[3:])
    elf_frames, elf_calls, indirect = parse_elf(objdump, elf)

    def base(name):  # "lib/step.c:pack.isra.0" -> "pack.isra.0"
        return name.split(":")[-1]

    def info(name):
        if name in frames:
            return frames[name], calls.get(name, set()), "gcc"
        b = base(name)
        if b in elf_frames:
            if b in indirect:
                raise SystemExit("stack-usage: %s makes an indirect call or sizes its frame at run time: no bound" % b)
            return elf_frames[b], elf_calls[b], "disassembly"
        if b.startswith("__builtin_") or b in ("memcpy", "memset") and b not in elf_frames:
            return 0, set(), "inlined"
        if b.startswith("__aeabi_") and b not in elf_frames:
            return 0, set(), "not linked"  # a libcall GCC planned, then expanded inline (a division by 2^32)
        raise SystemExit("stack-usage: no frame size for %s" % name)

    memo = {}

    def worst(name, path):
        if name in path:
            raise SystemExit("stack-usage: recursion through %s: no bound" % " -> ".join(path + [name]))
        if name in memo:
            return memo[name]
        if name in dynamic:
            raise SystemExit("stack-usage: %s has a dynamic frame" % name)
        frame, callees, how = info(name)
        best = (0, [])
        for c in sorted(callees):
            best = max(best, worst(c, path + [name]), key=lambda t: t[0])
        memo[name] = (frame + best[0], [(base(name), frame, how)] + best[1])
        return memo[name]

    total, path = worst(root, [])
    print("worst-case stack of %s: %d bytes" % (root, total))
    print("  deepest path: " + " -> ".join("%s %d" % (n, f) for n, f, _ in path))
    extern = [n for n, _, how in path if how == "disassembly"]
    if extern:
        print("  (frames of %s read from the image's disassembly)" % ", ".join(extern))
    if integer_only:
        reached = sorted({base(n) for n in memo})
        floating = [n for n in reached if FLOATING.match(n)]
        if floating:
            print("FAIL: %s reaches floating-point code: %s" % (root, ", ".join(floating)))
            return 1
        print("  integer only: none of the %d functions %s reaches is floating point" % (len(reached), root))
    return 0


if __name__ == "__main__":
    sys.exit(main())
