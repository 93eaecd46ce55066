#!/usr/bin/env python3
"""Where a step's time goes, and within the sphere-sphere kernel, which part of the law.

    benches/pile/kernel_profile.py BINARY [bench options]
        (default: --case pile --threads 1 --steps 2000)

Runs `BINARY bench ...` under `perf record -e cpu-clock` (the software clock: this VM has no
hardware counters), then prints the step's shares by function, as `perf report` would, and the
pair kernel's samples by part of the law. A sample's part is found from its address: `addr2line
-i` gives the inlined frames, the innermost one in src/pipeline/forces.rs names the line, and the
line falls in a function of that file or, within `pair_geometry` and `law`, under one of their
numbered comments ("// 1. geometry.", "// 4a. ..."). So the parts follow the source as it is
when the binary was built: run it from the checkout the binary was built from, with debug
information (the release profile keeps it).

The software clock's samples land on the instruction that retires after the one that waited
(a square root's wait shows on its first consumer), so a part's share is where the time goes,
not which instruction caused it. Nothing else may run while this one does.
"""
import collections
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FORCES = os.path.join(ROOT, "src", "pipeline", "forces.rs")


# Functions whose lines are one part.
LABELS = {
    "gi": "the spheres' data loaded (gi, gi3, gather3)",
    "gi3": "the spheres' data loaded (gi, gi3, gather3)",
    "gather3": "the spheres' data loaded (gi, gi3, gather3)",
    "pair_block": "the block's loop, and lines the compiler merged (pair_block, pair_range)",
    "pair_range": "the block's loop, and lines the compiler merged (pair_block, pair_range)",
    "put_records": "the records transposed and stored (put_records)",
}


def regions():
    """(first line, name) of each function of forces.rs and each numbered step within one,
    in line order; a line belongs to the last start at or before it."""
    starts = []
    fn = None
    for no, line in enumerate(open(FORCES), 1):
        m = re.match(r"\s*(?:pub(?:\([a-z]+\))? )?(?:unsafe )?fn ([a-z_0-9]+)", line)
        if m:
            fn = m.group(1)
            starts.append((no, fn))
            continue
        m = re.match(r"\s*// (\d[a-z]?)\. ([^.;:(]*)", line)
        if m and fn in ("pair_geometry", "law"):
            starts.append((no, f"{fn} {m.group(1)}. {m.group(2).strip()}"))
    return starts


def region_of(starts, line):
    name = "?"
    for no, n in starts:
        if no > line:
            break
        name = n
    return name


def binary_and_args(doc, default):
    """The binary and the bench options from the command line (`default` where none)."""
    if len(sys.argv) < 2:
        sys.exit(doc)
    return sys.argv[1], sys.argv[2:] or default


def kernel_parts(binary, costs):
    """`costs` ({file address in the kernel: count}) by part of the sphere-sphere law: a
    Counter of parts, and the count of the sphere-wall pairs' addresses. An address's part is
    named by its innermost inlined frame in forces.rs (from `addr2line -i`)."""
    ips = sorted(costs)
    out = subprocess.run(["addr2line", "-a", "-i", "-e", binary] + [hex(a) for a in ips],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    chains, cur = {}, None
    for line in out:
        if line.startswith("0x"):
            cur = int(line, 16)
            chains[cur] = []
        else:
            m = re.search(r"([^/]+\.rs):(\d+)", line)
            chains[cur].append((m.group(1), int(m.group(2))) if m else ("?", 0))
    starts = regions()
    kernel = collections.Counter()
    walls = 0
    for ip, n in costs.items():
        frames = [ln for f, ln in chains.get(ip, []) if f == "forces.rs"]
        names = [region_of(starts, ln) for ln in frames]
        if "wall_block" in names:
            walls += n
            continue
        if not any(x.startswith(("pair_", "law")) or x in ("gather3", "gi", "gi3", "untouched")
                   for x in names):
            continue
        kernel[LABELS.get(names[0], names[0])] += n
    return kernel, walls


def main():
    binary, args = binary_and_args(__doc__, ["--case", "pile", "--threads", "1", "--steps", "2000"])
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        run = subprocess.run(
            ["perf", "record", "-q", "-e", "cpu-clock", "-o", data, binary, "bench", *args],
            capture_output=True, text=True)
        if run.returncode != 0:
            sys.exit(f"perf record failed: {run.stderr.strip()}")
        print(run.stdout.strip().splitlines()[0])
        script = subprocess.run(
            ["perf", "script", "-i", data, "-F", "ip,sym,symoff", "--no-demangle"],
            capture_output=True, text=True, check=True).stdout
    # The binary may be position independent: a sample's address in the file is its symbol's
    # (from nm) plus its offset in it.
    addr = {}
    for line in subprocess.run(["nm", binary], capture_output=True, text=True).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3:
            addr[parts[2]] = int(parts[0], 16)
    demangled = {}
    by_sym = collections.Counter()
    by_ip = collections.Counter()
    for line in script.splitlines():
        parts = line.split()
        if len(parts) < 2:
            continue
        m = re.match(r"(.*)\+0x([0-9a-f]+)$", parts[1])
        sym, off = (m.group(1), int(m.group(2), 16)) if m else (parts[1], None)
        if sym not in demangled:
            d = subprocess.run(["c++filt", sym], capture_output=True, text=True).stdout.strip()
            demangled[sym] = re.sub(r"::h[0-9a-f]{16}$", "", d)
        by_sym[demangled[sym]] += 1
        if "blocks_" in sym and off is not None and sym in addr:
            by_ip[addr[sym] + off] += 1
    total = sum(by_sym.values())
    print(f"{total} samples; by function:")
    for sym, n in by_sym.most_common(8):
        print(f"  {100 * n / total:5.1f}%  {sym}")
    kernel, walls = kernel_parts(binary, by_ip)
    k = sum(kernel.values())
    print(f"the sphere-sphere kernel: {100 * k / total:.1f}% of the samples "
          f"(sphere-wall {100 * walls / total:.1f}%); its samples by part:")
    for name, n in kernel.most_common():
        if 100 * n / k >= 0.5:
            print(f"  {100 * n / k:5.1f}%  {name}")


if __name__ == "__main__":
    main()
