#!/usr/bin/env bash
# Runs the paper's whole study (scenarios/sweeps/paper-study.toml, 140 drops from 6
# preparations) into runs/paper-study, in the order its pictures and tables need the drops:
# sample A (seed 1) on both cores, then Fig. 17's ten drops (TA1a-TA5a, TA1g-TA5g) and TA3b
# with the Fig. 9 snapshots on two lanes, then the aluminium sample's second and third packings
# (the scatter the conclusions need), then every other case with `sweep --jobs 2`, and last
# the series of the single-drop figures where another machine ran their drops
# (scripts/paper_study_series.sh).
# Every step resumes (a finished case is skipped, a killed one continues from its checkpoint),
# so the script can be run again after any interruption. GRAINFALL (default: grainfall on
# PATH) names the binary.
set -euo pipefail
cd "$(dirname "$0")/.."
GF=${GRAINFALL:-grainfall}
SW=scenarios/sweeps/paper-study.toml
OUT=runs/paper-study
FIG9=0,0.126,0.210,0.269,0.295,0.320,0.379,0.463,0.632,0.800
# A study committed part-way (scripts/paper_study_sync.sh) continues from what it holds.
if [ -d docs/paper-study/run ]; then
  mkdir -p "$OUT/samples" "$OUT/cases"
  [ -f "$OUT/sweep.toml" ] || cp docs/paper-study/run/sweep.toml "$OUT/"
  cp -n docs/paper-study/run/samples/*.sample "$OUT/samples/" 2>/dev/null || true
  for d in docs/paper-study/run/cases/*/; do
    [ -d "$d" ] || continue
    c=$(basename "$d")
    [ -f "$OUT/cases/$c/summary.json" ] || { mkdir -p "$OUT/cases/$c" && cp "$d/summary.json" "$OUT/cases/$c/"; }
  done
  # The Fig. 9 drop's pictures are published; its summary says it has run.
  if [ -f docs/paper-study/run/fig9/TA3b/summary.json ] && [ ! -f "$OUT/fig9/TA3b/summary.json" ]; then
    mkdir -p "$OUT/fig9/TA3b" && cp docs/paper-study/run/fig9/TA3b/summary.json "$OUT/fig9/TA3b/"
  fi
fi
case_() { nice -n 10 "$GF" sweep "$SW" --out "$OUT" --case "$1" --threads "${2:-1}"; }
lane() { for c in "$@"; do case_ "$c"; done; }
case_ TA3b 2
# TA3b again with the snapshots of the paper's Fig. 9 (the same drop: snapshots do not change
# a step), for `grainfall render`.
if [ ! -f "$OUT/fig9/TA3b/summary.json" ]; then
  nice -n 10 "$GF" drop --sample "$OUT/samples/A.sample" --beta 0.002 --h0-mm 425 \
    --name TA3b --out "$OUT/fig9/TA3b" --threads 2 --snapshot-at-real-s "$FIG9" --resume
fi
lane TA1a TA3a TA5a TA2g TA4g &
lane TA2a TA4a TA1g TA3g TA5g &
wait
# The aluminium sample's other two packings at the replicated heights next: the scatter
# between packings is what the conclusions wait for (one lane each packing, so that a point's
# three drops finish together).
lane TA1a.r2 TA1b.r2 TA1c.r2 TA2a.r2 TA2b.r2 TA2c.r2 TA3a.r2 TA3b.r2 TA3c.r2 TA4a.r2 TA4b.r2 TA4c.r2 TA5a.r2 TA5b.r2 TA5c.r2 &
lane TA1a.r3 TA1b.r3 TA1c.r3 TA2a.r3 TA2b.r3 TA2c.r3 TA3a.r3 TA3b.r3 TA3c.r3 TA4a.r3 TA4b.r3 TA4c.r3 TA5a.r3 TA5b.r3 TA5c.r3 &
wait
nice -n 10 "$GF" sweep "$SW" --out "$OUT" --jobs 2
# The single-drop figures' series, where the drops ran on another machine (their summaries are
# committed, their series are not): remade and checked against the committed state hashes.
GRAINFALL="$GF" scripts/paper_study_series.sh
