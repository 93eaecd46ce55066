#!/bin/bash
# Interleaved speed series on the bench pile against LAMMPS (issue 30's protocol):
#   benches/pile/series.sh ROUNDS [A_BINARY]
# each round: A_BINARY (optional: a build to compare with, e.g. the one before a change) and
# GRAINFALL (default target/release/grainfall) on `bench --case pile --threads 1 --steps 4000`,
# LAMMPS `gran/hertz/history` on its settled 6000 pile (LMP, default lmp; LMP_PILE, the folder
# where ../shared/bench/lammps/README.md's `in.pile` wrote pile_B.restart; 10,000 steps of
# in.settled), GRAINFALL on two threads, and its 48000 pile on one and two threads (1000 steps;
# settled once by the ramp, cached). Prints whole-run particle-steps/s and the ratios. With
# CPU_PAIR (a `cpu_pair` built from benches/pile/cpu_pair.c), also the round trip of one cache
# line between the VM's CPUs 0 and 1 just before and just after the two-thread run: about
# 110 ns where the host has put them on one core complex, about 480 ns where far apart
# (docs/performance.md, "Two threads and where the host puts the two CPUs"). For timing:
# nothing else may run.
set -e
rounds=${1:?usage: series.sh ROUNDS [A_BINARY]}; A=${2:-}
B=${GRAINFALL:-target/release/grainfall}; LMP=${LMP:-lmp}; PILE=${LMP_PILE:?LMP_PILE: folder with pile_B.restart and in.settled}
r() { "$@" --json | python3 -c 'import json,sys; print("%.4e" % json.load(sys.stdin)["particle_steps_per_s"])'; }
ping() { if [ -n "${CPU_PAIR:-}" ]; then "$CPU_PAIR" pingpong | sed -n 's/.*round trip \([0-9.]*\) ns.*/\1/p'; else echo 0; fi; }
for k in $(seq "$rounds"); do
  a=0; [ -n "$A" ] && a=$(r "$A" bench --case pile --threads 1 --steps 4000)
  b=$(r "$B" bench --case pile --threads 1 --steps 4000)
  (cd "$PILE" && OMP_NUM_THREADS=1 "$LMP" -in in.settled -var model B -var nsteps 10000 -log none -screen l.txt >/dev/null)
  t=$(sed -n 's/^Loop time of \([0-9.e+-]*\) on.*/\1/p' "$PILE/l.txt" | tail -1)
  p1=$(ping)
  b2=$(r "$B" bench --case pile --threads 2 --steps 4000)
  p2=$(ping)
  g1=$(r "$B" bench --case pile --particles 48000 --threads 1 --steps 1000)
  g2=$(r "$B" bench --case pile --particles 48000 --threads 2 --steps 1000)
  python3 - "$k" "$a" "$b" "$t" "$b2" "$g1" "$g2" "$p1" "$p2" <<'PY'
import sys
k, a, b, t, b2, g1, g2, p1, p2 = sys.argv[1], *map(float, sys.argv[2:])
l = 6000 * 10000 / t
old = f" A {a:.3e} (A/LAMMPS {a / l:.2f})" if a else ""
ping = f"; CPUs 0-1 round trip {p1:.0f}/{p2:.0f} ns" if p1 else ""
print(f"round {k}:{old} grainfall {b:.3e} LAMMPS {l:.3e} ratio {b / l:.2f} | 2 threads {b2:.3e} "
      f"(x{b2 / b:.2f}{ping}) | 48000: 1 thread {g1:.3e} (cost x{8 * b / g1:.2f}), 2 threads {g2:.3e} "
      f"(cost x{8 * b2 / g2:.2f})")
PY
done
