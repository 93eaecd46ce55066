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
# Figures need the series of their drops: where some are not in runs/paper-study (the study
# went on on another machine from the committed summaries), a redrawn figure replaces the
# committed one only if it lacks no drop the committed one has (figures/not-drawn.txt lists
# what each published figure lacks), and report.html stays if any figure did, with the figures
# published this time put into it (scripts/paper_study_report_merge.py).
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
# A figure lacks the drops whose series are not on this machine (a study continued on another
# one from the committed summaries); its note on the image names them ("Not drawn: TA1b, ..."),
# and its SVG, which `grainfall figures` writes for every figure, holds the note. A redrawn
# figure replaces the committed one only where it lacks no drop that the committed one has;
# $FIG/not-drawn.txt keeps what each published figure lacks (the dispersion pictures are
# published without their SVG).
NOTES=$FIG/not-drawn.txt
touch "$NOTES"
kept=()
published=()
lacks() { { [ -f "$1" ] && grep -o 'Not drawn: [^(<]*' "$1" | head -1 | sed 's/^Not drawn: //; s/ *$//' | tr ',' '\n' | tr -d ' '; } | sort -u || true; }
noted() { { grep "^$1:" "$NOTES" || true; } | head -1 | cut -d: -f2 | tr ' ' '\n' | sed '/^$/d' | sort -u; }
# publish SRC_PNG DEST_PNG: SRC_PNG's SVG beside it names what it lacks.
publish() {
  local src=$1 dst=$2 b new old
  b=$(basename "$dst")
  [ -f "$src" ] || { [ -f "$dst" ] && kept+=("$b"); return 0; }
  new=$(lacks "${src%.png}.svg")
  # A committed copy with the same bytes is the same drawing: what the redrawn one lacks.
  if [ -f "$dst" ] && ! cmp -s "$src" "$dst"; then
    if grep -q "^$b:" "$NOTES"; then old=$(noted "$b"); else old=$(lacks "${dst%.png}.svg"); fi
    if [ -n "$(comm -23 <(echo "$new" | sed '/^$/d') <(echo "$old" | sed '/^$/d'))" ]; then
      kept+=("$b")
      return 0
    fi
  fi
  cp "$src" "$dst"
  published+=("$b")
  case "$b" in
    dispersion_*) ;;
    *) [ -f "${src%.png}.svg" ] && cp "${src%.png}.svg" "${dst%.png}.svg" ;;
  esac
  { grep -v "^$b:" "$NOTES" || true; echo "$b: $(echo "$new" | tr '\n' ' ' | sed 's/ *$//')"; } | sort > "$NOTES.new"
  mv "$NOTES.new" "$NOTES"
}
# Drawn in the case folders, only where the drop has its series: complete or absent.
put() { if [ -f "$1" ]; then cp "$1" "$2"; else kept+=("$(basename "$2")"); fi; }
put "$OUT/cases/TA3b/profile.png" "$FIG/TA3b_profile.png"
put "$OUT/cases/TA4a/energies.png" "$FIG/TA4a_energies.png"
put "$OUT/cases/TA4a/coordination.png" "$FIG/TA4a_coordination.png"
report_kept() {
  if [ ${#kept[@]} -gt 0 ]; then
    echo "kept the committed $(printf "%s\n" "${kept[@]}" | sort -u | tr "\n" " " | sed "s/ $//"): the redrawn ones lack drops that these have (or their drops' series are not in $OUT)"
  fi
}
if [ -z "$tally" ] || [ "$done_" != "$total" ]; then
  for h in 225 1000; do
    for k in energy_potential energy_kinetic energy_total coordination; do
      publish "$OUT/figures/${k}_aluminium_h$h.png" "$FIG/${k}_aluminium_h$h.png"
    done
  done
  report_kept
  echo "published the single-drop figures into $FIG (${tally:-no drops finished}); results.csv, summary.csv and report.html wait for the rest"
  exit 0
fi
"$GF" report "$OUT" > /dev/null
cp "$OUT/results.csv" "$OUT/summary.csv" "$DOC/"
for f in "$OUT"/figures/*.png; do
  publish "$f" "$FIG/$(basename "$f")"
done
report_kept
# The report embeds the redrawn figures: where some were kept, the committed report stays,
# with the figures published just now (whole, or with no fewer drops) put in its place.
if [ ${#kept[@]} -gt 0 ] && [ -f "$DOC/report.html" ]; then
  [ ${#published[@]} -eq 0 ] || python3 scripts/paper_study_report_merge.py "$DOC/report.html" "$OUT/report.html" "${published[@]}"
  echo "published all $total drops: $DOC/results.csv, summary.csv and $FIG; kept the committed report.html, whose figures have drops that $OUT/report.html lacks, with the figures published now put in (scripts/paper_study_series.sh remakes the others' series, then run this again)"
else
  cp "$OUT/report.html" "$DOC/"
  echo "published all $total drops: $DOC/results.csv, summary.csv, report.html and $FIG"
fi
