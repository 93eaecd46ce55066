#!/bin/sh
# Wide size ratios, grainfall against LAMMPS (neighbor multi) on the same packings:
#   benches/wide-sizes/run.sh OUTDIR [STEPS] [THREADS] [STATE]
# makes the three packings (make_packings.py) in OUTDIR if they are not there, imports each
# (`grainfall import`); with STATE `settled` (default `loose`: the stirred packing as made)
# settles each first into a pile (`grainfall bench --sample X --settle ramp`: collapsed at real
# gravity, lowered to the study's, about a minute each, cached in OUTDIR/settled); exports
# the packing for LAMMPS (`grainfall export --format lammps-data`), runs
# `grainfall bench --sample` and `lmp -in in.wide.lmp` for STEPS steps (default 2000) on
# THREADS threads (default 1; LAMMPS with `mpirun -np THREADS` where it is more than 1), and
# prints particle-steps per second side by side. For timing: nothing else may run.
# GRAINFALL and LMP name the binaries (default target/release/grainfall and lmp).
set -e
out=$1; steps=${2:-2000}; threads=${3:-1}; state=${4:-loose}
here=$(dirname "$0")
g=${GRAINFALL:-target/release/grainfall}
lmp=${LMP:-lmp}
[ -n "$out" ] || { sed -n 2,13p "$0"; exit 2; }
case $state in loose|settled) ;; *) echo "STATE $state: allowed loose or settled" >&2; exit 2;; esac
mkdir -p "$out"
[ -f "$out/containers.txt" ] || python3 "$here/make_packings.py" "$out"
printf '%-18s %6s %7s %14s %14s %8s\n' packing steps threads grainfall lammps ratio
while read -r kind box; do
  [ -f "$out/$kind.sample" ] || "$g" import "$out/$kind.csv" --format csv --container-mm "$box" \
    --out "$out/$kind.sample" >/dev/null 2>&1
  sample=$out/$kind.sample; name=$kind
  if [ "$state" = settled ]; then
    sample=$("$g" bench --sample "$sample" --settle ramp --cache "$out/settled" --steps 1 --json \
      | python3 -c 'import json,sys; print(json.load(sys.stdin)["settled_sample"])')
    name=$kind.settled
  fi
  [ -f "$out/$name.data" ] || "$g" export "$sample" --format lammps-data \
    --out "$out/$name.data" >/dev/null 2>&1
  json=$("$g" bench --sample "$sample" --steps "$steps" --threads "$threads" --json)
  echo "$json" >"$out/$name.bench.json"
  gf=$(echo "$json" | python3 -c 'import json,sys; print("%.3e" % json.load(sys.stdin)["particle_steps_per_s"])')
  dt=$(echo "$json" | python3 -c 'import json,sys; print(repr(json.load(sys.stdin)["dt_s"]))')
  # grainfall's skin of an imported sample (0.1 of the mean radius) and its size classes
  # (diameter bands of a factor 2 from the smallest) as LAMMPS collections.
  set -- $(python3 - "$out/$kind.csv" <<'PY'
import sys
r = [float(l.split(",")[4]) for l in open(sys.argv[1]).readlines()[1:]]
skin = 0.1 * sum(r) / len(r)
d_min, d_max = 2 * min(r), 2 * max(r)
cuts, top = [], 2 * d_min
while top <= d_max:
    if any(top / 2 <= 2 * x < top for x in r):
        cuts.append(top)
    top *= 2
cuts.append(d_max * 1.001)
print(repr(skin), len(cuts), " ".join(repr(c) for c in cuts))
PY
)
  skin=$1; shift
  IFS=, read -r w d h <<EOB
$box
EOB
  run_lmp="$lmp"
  [ "$threads" -gt 1 ] && run_lmp="mpirun -np $threads $lmp"
  $run_lmp -in "$here/in.wide.lmp" -log none -screen "$out/$name.lammps.txt" -var data "$out/$name.data" \
    -var W "$(python3 -c "print($w/1000)")" -var D "$(python3 -c "print($d/1000)")" \
    -var H "$(python3 -c "print($h/1000)")" -var dt "$dt" -var nsteps "$steps" \
    -var skin "$skin" -var cuts "$*"
  lm=$(sed -n 's/^Loop time of \([0-9.e+-]*\) on .* for \([0-9]*\) steps with \([0-9]*\) atoms.*/\1 \2 \3/p' \
    "$out/$name.lammps.txt" | tail -1 | python3 -c 'import sys; t,s,n=map(float,sys.stdin.read().split()); print("%.3e" % (n*s/t))')
  ratio=$(python3 -c "print('%.2f' % ($gf / $lm))")
  printf '%-18s %6s %7s %14s %14s %8s\n' "$name" "$steps" "$threads" "$gf" "$lm" "$ratio"
done <"$out/containers.txt"
