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
    binary, args = kernel_profile.binary_and_args(
        __doc__, ["--case", "pile", "--threads", "1", "--steps", "250"])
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
    parts, walls = kernel_profile.kernel_parts(binary, {a - shift: n for a, n in cost.items()})
    total = sum(cost.values())
    print(f"{KERNEL}: {total / per:.1f} instructions per particle-step, of which the sphere-wall "
          f"pairs {walls / per:.1f} and the sphere-sphere law by part:")
    for name, n in parts.most_common():
        if n / per >= 0.5:
            print(f"  {n / per:6.1f}  {name}")
    rest = total - walls - sum(parts.values())
    print(f"  {rest / per:6.1f}  (the dispatch and lines outside the law's functions)")


if __name__ == "__main__":
    main()
