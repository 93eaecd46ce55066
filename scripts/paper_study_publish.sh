#!/usr/bin/env bash
# Publishes the study's figures of single drops into docs/paper-study/figures/, and once all
# 140 drops have finished, its tables and report. These need the drops' time series, which only
# the machine that ran them holds (runs/paper-study; docs/paper-study/run/ keeps the summaries
# alone), so unlike scripts/paper_study_page.py this does not run on a clean checkout.
#
#   figures/  the paper's Figs. 11, 14-16, 20 and 21 from the first packing of sample A
#             (`grainfall figures` draws the single-drop figures from each case's first seed):
#             energy_{potential,kinetic,total}_aluminium_h{225,1000}.png,
#             coordination_aluminium_h{225,1000}.png, TA3b_profile.png, TA4a_energies.png,
#             TA4a_coordination.png
#   when complete: results.csv, summary.csv and report.html beside the page, and every figure
#             of `grainfall figures` in figures/ (PNG, and SVG but for the dispersion pictures,
#             whose 6000 discs make SVGs of megabytes; their PNG serves)
#
# GRAINFALL (default: grainfall on PATH) names the binary. Commit docs/paper-study after it.
# Figures need the series of their drops: where those are not in runs/paper-study (the study
# went on on another machine from the committed summaries), the committed figure stays.
set -euo pipefail
cd "$(dirname "$0")/.."
GF=${GRAINFALL:-grainfall}
OUT=runs/paper-study
DOC=docs/paper-study
FIG=$DOC/figures
[ -f "$OUT/sweep.toml" ] || { echo "no study in $OUT: run scripts/paper_study_run.sh first" >&2; exit 1; }
# "wrote runs/paper-study/results.csv: N finished case(s) of M"
tally=$("$GF" collect "$OUT" 2>&1 | grep -o '[0-9]* finished case(s) of [0-9]*' || true)
read -r done_ _ _ _ total <<< "$tally"
"$GF" figures "$OUT" --out "$OUT/figures" > /dev/null
mkdir -p "$FIG"
# A figure whose drops' series are not on this machine (a study continued on another one from
# the committed summaries) keeps its committed copy.
kept=()
put() { if [ -f "$1" ]; then cp "$1" "$2"; else kept+=("$(basename "$2")"); fi; }
for h in 225 1000; do
  for k in energy_potential energy_kinetic energy_total coordination; do
    put "$OUT/figures/${k}_aluminium_h$h.png" "$FIG/${k}_aluminium_h$h.png"
  done
done
put "$OUT/cases/TA3b/profile.png" "$FIG/TA3b_profile.png"
put "$OUT/cases/TA4a/energies.png" "$FIG/TA4a_energies.png"
put "$OUT/cases/TA4a/coordination.png" "$FIG/TA4a_coordination.png"
if [ ${#kept[@]} -gt 0 ]; then
  echo "kept the committed ${kept[*]}: their drops' series are not in $OUT"
fi
if [ -z "$tally" ] || [ "$done_" != "$total" ]; then
  echo "published the single-drop figures into $FIG (${tally:-no drops finished}); results.csv, summary.csv and report.html wait for the rest"
  exit 0
fi
"$GF" report "$OUT" > /dev/null
cp "$OUT/results.csv" "$OUT/summary.csv" "$OUT/report.html" "$DOC/"
# A kept figure's redrawn PNG and SVG lack its drops' lines: neither replaces the committed PNG.
is_kept() { local k; for k in "${kept[@]}"; do [ "${k%.png}" = "${1%.*}" ] && return 0; done; return 1; }
for f in "$OUT"/figures/*.png "$OUT"/figures/*.svg; do
  b=$(basename "$f")
  case "$b" in dispersion_*.svg) continue ;; esac
  if [ ${#kept[@]} -gt 0 ] && is_kept "$b"; then continue; fi
  cp "$f" "$FIG/"
done
echo "published all $total drops: $DOC/results.csv, summary.csv, report.html and $FIG"
if [ ${#kept[@]} -gt 0 ]; then
  echo "report.html lacks the series of the kept figures' drops: run scripts/paper_study_series.sh, then this again"
fi
