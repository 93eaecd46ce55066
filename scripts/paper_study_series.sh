#!/usr/bin/env bash
# Remakes the time series of finished drops whose series are not on this machine, for the
# single-drop figures (the paper's Figs. 11, 14-17, 20 and 21: sample A's first packing at 225
# and 1000 mm, and TA3b). docs/paper-study/run/ keeps only each drop's summary.json, so a study
# continued on another machine has the summaries of drops it did not run but not their
# series.csv, VTK snapshots or plots.
#
# Each drop is run again from its committed sample into runs/paper-study/rerun/NAME, two at a
# time on one thread each, and its state hash compared with the committed summary's: the same
# bits (same sample, same settings, any machine and thread count) or the script stops with
# both hashes. Only then are the files copied into runs/paper-study/cases/NAME/ beside its
# summary, where `grainfall figures` and scripts/paper_study_publish.sh find them.
#
# usage: scripts/paper_study_series.sh [NAME ...]   (default: TA1a-TA5a, TA1g-TA5g, TA3b)
# GRAINFALL (default: grainfall on PATH) names the binary. Drops already remade are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
GF=${GRAINFALL:-grainfall}
OUT=runs/paper-study
[ -f "$OUT/sweep.toml" ] || { echo "no study in $OUT: run scripts/paper_study_run.sh first" >&2; exit 1; }
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(TA1a TA2a TA3a TA4a TA5a TA1g TA2g TA3g TA4g TA5g TA3b)
field() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"; }
remake() {
  local c=$1 s="$OUT/cases/$1/summary.json" r="$OUT/rerun/$1"
  [ -f "$s" ] || { echo "$c: no summary in $OUT/cases/$c: it has not finished" >&2; return 1; }
  [ -f "$OUT/cases/$c/series.csv" ] && { echo "$c: has its series"; return 0; }
  local sample beta h0 seed
  beta=$(field "$s" beta)
  h0=$(field "$s" h0_mm)
  seed=$(field "$s" seed)
  case "$c" in
    TA*) sample=A ;;
    TS*) sample=S ;;
    *) echo "$c: not a paper test name" >&2; return 1 ;;
  esac
  [ "$seed" = 1 ] || sample="$sample.r$seed"
  mkdir -p "$OUT/rerun"
  nice -n 10 "$GF" drop --sample "$OUT/samples/$sample.sample" --beta "$beta" --h0-mm "$h0" \
    --name "$c" --threads 1 --damping "$(field "$s" damping)" --out "$r" --resume > "$r.log" 2>&1 ||
    { echo "$c: the drop failed: $r.log" >&2; return 1; }
  local want got
  want=$(field "$s" state_hash)
  got=$(field "$r/summary.json" state_hash)
  if [ "$want" != "$got" ]; then
    echo "$c: the remade drop's state $got is not the committed $want: its series would not be the drop's" >&2
    return 1
  fi
  # The committed summary stays (its wall clock is the study's).
  (cd "$r" && find . -mindepth 1 -maxdepth 1 ! -name summary.json ! -name checkpoint.bin -exec cp -r {} "../../cases/$c/" \;)
  echo "$c: remade, state $got as committed"
}
# Two lanes, one thread each, as the sweep runs its drops.
lane() { for c in "$@"; do remake "$c"; done; }
a=() b=()
for i in "${!names[@]}"; do
  if ((i % 2)); then b+=("${names[$i]}"); else a+=("${names[$i]}"); fi
done
lane "${a[@]}" &
pa=$!
rc=0
[ ${#b[@]} -eq 0 ] || lane "${b[@]}" || rc=1
wait $pa || rc=1
exit $rc
