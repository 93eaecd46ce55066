#!/bin/bash
# Every measurement issue 30 asks of a machine kind, in one unattended run:
#   benches/survey.sh OUT [PARTS]
# PARTS (default all of them, in this order; a comma-separated subset runs only those):
#   machine   what the machine is: lscpu, and `bench --json`'s cpu_id, cpu_flags, logical_cpus
#   series    benches/pile/series.sh 6: one thread against LAMMPS, two threads against one, the
#             48000 pile against the 6000 (needs LMP and LMP_PILE, as series.sh; CPU_PAIR if set)
#   alternate `bench --alternate pipeline=...` both ways, on the AVX2 and the default path
#   chunks    `bench --chunk-times` on one and on two threads
#   drops     four full-size drops from the study's sample A, two one-thread drops side by side
#             as `sweep --jobs 2` runs them (TA1a with TA5a, TA2a with TA4a), then
#             scripts/paper_sweep_estimate.py on them; then TA3b alone on two threads
#   prepare   `prepare paper:SA --threads 2`, direct and with --settle-gravity-factor 300
# Each part's output goes to OUT/PART.log, and OUT/survey.log has when each started and ended.
# GRAINFALL names the binary (default target/release/grainfall). Nothing else may run: these
# are timings. About 30 minutes on an AVX2 Zen 3, 15 on a Zen 5 (the drops and the preparation
# take most of it); the 48000 pile is settled once (about a minute) and cached.
set -euo pipefail
out=${1:?usage: benches/survey.sh OUT [machine,series,alternate,chunks,drops,prepare]}
parts=${2:-machine,series,alternate,chunks,drops,prepare}
gf=${GRAINFALL:-target/release/grainfall}
here=$(cd "$(dirname "$0")/.." && pwd)
sample=$here/docs/paper-study/run/samples/A.sample
mkdir -p "$out"
log() { echo "$(date -u +%FT%TZ) $*" | tee -a "$out/survey.log"; }
wants() { [[ ",$parts," == *",$1,"* ]]; }

if wants machine; then
  log "machine"
  {
    lscpu
    "$gf" bench --case pile --steps 20 --warm-up-ms 0 --json |
      python3 -c 'import json,sys; d=json.load(sys.stdin); print(json.dumps({k: d[k] for k in ("cpu", "cpu_id", "cpu_flags", "logical_cpus", "simd") if k in d}, indent=1))'
  } > "$out/machine.log" 2>&1
fi

if wants series; then
  log "series"
  if [ -z "${LMP_PILE:-}" ]; then
    log "series skipped: LMP_PILE is not set (see benches/pile/series.sh)"
  else
    GRAINFALL=$gf "$here/benches/pile/series.sh" 6 > "$out/series.log" 2>&1
  fi
fi

if wants alternate; then
  log "alternate"
  {
    for simd in avx2 auto; do
      s=(); [ "$simd" = avx2 ] && s=(--simd avx2)
      for way in "--pipeline off --alternate pipeline=on" "--pipeline on --alternate pipeline=off"; do
        echo "== ${s[*]:-default path} $way"
        # shellcheck disable=SC2086
        "$gf" bench --case pile --threads 1 --steps 8000 --segments 80 "${s[@]}" $way
      done
    done
  } > "$out/alternate.log" 2>&1
fi

if wants chunks; then
  log "chunks"
  {
    # With CPU_PAIR, the round trip between the two CPUs before and after each run: a slow
    # worker's chunks in the far placement are the host's, not the team's (performance.md).
    ping() { if [ -n "${CPU_PAIR:-}" ]; then "$CPU_PAIR" pingpong; fi; }
    for t in 1 2 1 2; do
      echo "== $t thread(s)"
      ping
      "$gf" bench --case pile --threads "$t" --steps 2000 --chunk-times
      ping
    done
  } > "$out/chunks.log" 2>&1
fi

if wants drops; then
  log "drops"
  d=$out/drops
  mkdir -p "$d"
  drop() { "$gf" drop --sample "$sample" --beta "$2" --h0-mm "$3" --threads "$4" --out "$d/$1" > "$d/$1.log" 2>&1; }
  for pair in "TA1a 0.0005 TA5a 0.005" "TA2a 0.001 TA4a 0.003"; do
    read -r n1 b1 n2 b2 <<< "$pair"
    log "drops: $n1 and $n2 side by side"
    drop "$n1" "$b1" 225 1 &
    first=$!
    drop "$n2" "$b2" 225 1
    wait "$first"
  done
  python3 "$here/scripts/paper_sweep_estimate.py" "$d"/{TA1a,TA5a,TA2a,TA4a}/summary.json > "$out/drops.log" 2>&1
  log "drops: TA3b on two threads"
  drop TA3b 0.002 425 2
  # Each drop's result line (h_f, steps, wall clock) and state hash: the study's own runs give
  # the same bits on every machine (docs/paper-study).
  for t in TA1a TA5a TA2a TA4a TA3b; do
    echo "$t: $(grep ': h_f = ' "$d/$t.log" | tail -n 1), state $(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["state_hash"])' "$d/$t/summary.json")" >> "$out/drops.log"
  done
fi

if wants prepare; then
  log "prepare"
  p=$out/prepare
  mkdir -p "$p"
  {
    echo "== direct"
    "$gf" prepare paper:SA --threads 2 --out "$p/SA.sample"
    echo "== --settle-gravity-factor 300"
    "$gf" prepare paper:SA --threads 2 --settle-gravity-factor 300 --out "$p/SA-ramp.sample"
  } > "$out/prepare.log" 2>&1
fi
log "done"
