#!/bin/bash
# Two builds compared on a machine whose speed drifts: N interleaved pairs of short runs.
#   benches/pile/ab.sh N A_BINARY B_BINARY [bench options]   (default: --case pile --threads 1 --steps 1000)
# Each pair runs A then B with the same `grainfall bench` options; prints both builds' median and
# best rates (particle-steps/s), the median of the per-pair ratios B/A, and the state hashes
# (which must be one: builds that differ in bits are not the same experiment). Run it again
# with A and B swapped: the second run of a pair may find the machine warmer. For timing:
# nothing else may run.
set -euo pipefail
n=${1:?usage: ab.sh N A_BINARY B_BINARY [bench options]}; A=${2:?A_BINARY}; B=${3:?B_BINARY}; shift 3
[ $# -gt 0 ] || set -- --case pile --threads 1 --steps 1000
for _ in $(seq "$n"); do
  for X in "$A" "$B"; do
    "$X" bench "$@" --json | python3 -c 'import json,sys; j=json.load(sys.stdin); print(j["particle_steps_per_s"], j["state_hash"])'
  done | tr '\n' ' '
  echo
done | python3 -c '
import statistics as st, sys
a, b, hashes = [], [], set()
for line in sys.stdin:
    x = line.split()
    a.append(float(x[0])); b.append(float(x[2])); hashes.update((x[1], x[3]))
r = [y / x for x, y in zip(a, b)]
print(f"A: median {st.median(a):.3e}, best {max(a):.3e} | B: median {st.median(b):.3e}, best {max(b):.3e} | "
      f"B/A: median of the {len(r)} ratios {st.median(r):.3f} (quartiles {st.quantiles(r)[0]:.3f}-{st.quantiles(r)[2]:.3f}), "
      f"bests {max(b) / max(a):.3f} | state {sorted(hashes)}")'
