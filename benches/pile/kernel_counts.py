#!/usr/bin/env python3
"""Instructions per particle-step of the sphere-sphere kernel, by part of the law, under callgrind.

    benches/pile/kernel_counts.py BINARY [bench options]
        (default: --case pile --threads 1 --steps 250)

The deterministic complement of `kernel_profile.py`: runs `BINARY bench ... --simd avx2
--warm-up-ms 0 --json` under `valgrind --tool=callgrind` (valgrind has no AVX-512, so the AVX2
path; its counts do not depend on the machine or on what else runs), takes the instructions
executed at each address of the AVX2 kernel (`blocks_avx2`), and sorts them into the parts of
`src/pipeline/forces.rs` that `kernel_profile.py` uses (the innermost inlined frame in that
file names the part). Prints the largest functions' instructions and each part's, per
particle-step (the bench's particles times its steps). Run it from the checkout the binary was built from, with debug information
(the release profile keeps it). A run of 250 steps of the 6000 pile takes about 2 minutes.
"""
import collections
import json
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import kernel_profile  # noqa: E402  (the parts of the law, from the source)

KERNEL = "blocks_avx2"


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    binary = sys.argv[1]
    args = sys.argv[2:] or ["--case", "pile", "--threads", "1", "--steps", "250"]
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "callgrind.out")
        run = subprocess.run(
            ["valgrind", "--tool=callgrind", "--dump-instr=yes", "--dump-line=no",
             "--compress-pos=no", "--compress-strings=no", f"--callgrind-out-file={out}",
             binary, "bench", *args, "--simd", "avx2", "--warm-up-ms", "0", "--json"],
            capture_output=True, text=True)
        if run.returncode != 0:
            sys.exit(f"callgrind failed: {run.stderr.strip()[-2000:]}")
        bench = json.loads(run.stdout)
        cost = collections.Counter()
        by_fn = collections.Counter()
        fn, skip = "", False
        for line in open(out):
            if line.startswith("fn="):
                fn = line[3:].strip()
            elif line.startswith("calls="):
                skip = True  # the next line is the call's inclusive cost
            elif skip:
                skip = False
            elif line.startswith("0x"):
                addr, ir = line.split()[:2]
                by_fn[fn] += int(ir)
                if KERNEL in fn:
                    cost[int(addr, 16)] += int(ir)
    if not cost:
        sys.exit(f"no instructions of {KERNEL} in the profile")
    per = bench["particles"] * bench["steps"]
    print(f"{bench['case']} {bench['particles']} spheres, {bench['steps']} steps, "
          f"state {bench['state_hash']}")
    # Whole functions (the set-up's too, spread over the steps: compare a run of fewer steps
    # for what does not grow with them).
    print(f"all: {sum(by_fn.values()) / per:.1f} instructions per particle-step; the largest functions:")
    for name, n in by_fn.most_common(6):
        print(f"  {n / per:6.1f}  {re.sub(r'::h[0-9a-f]{16}$', '', name)[-90:]}")
    # The binary may be position independent: the kernel's lowest executed address is its
    # entry, which nm gives as a file address.
    entry = None
    for line in subprocess.run(["nm", binary], capture_output=True, text=True).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and KERNEL in parts[2]:
            entry = int(parts[0], 16)
            break
    if entry is None:
        sys.exit(f"{KERNEL} not in the binary's symbols")
    shift = min(cost) - entry
    ips = sorted(cost)
    lines = subprocess.run(["addr2line", "-a", "-i", "-e", binary] + [hex(a - shift) for a in ips],
                           capture_output=True, text=True, check=True).stdout.splitlines()
    chains, cur = {}, None
    for line in lines:
        if line.startswith("0x"):
            cur = int(line, 16) + shift
            chains[cur] = []
        else:
            m = re.search(r"([^/]+\.rs):(\d+)", line)
            chains[cur].append((m.group(1), int(m.group(2))) if m else ("?", 0))
    starts = kernel_profile.regions()
    parts = collections.Counter()
    for ip, n in cost.items():
        frames = [ln for f, ln in chains.get(ip, []) if f == "forces.rs"]
        names = [kernel_profile.region_of(starts, ln) for ln in frames]
        parts[kernel_profile.LABELS.get(names[0], names[0]) if names else "?"] += n
    print(f"{KERNEL}: {sum(parts.values()) / per:.1f} instructions per particle-step; by part:")
    for name, n in parts.most_common():
        if n / per >= 0.5:
            print(f"  {n / per:6.1f}  {name}")


if __name__ == "__main__":
    main()
