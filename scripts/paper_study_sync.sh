#!/usr/bin/env bash
# Copies what the study (scripts/paper_study_run.sh) has finished in runs/paper-study into
# docs/paper-study/run/, to be committed: the sweep record, the prepared samples and each
# finished case's summary.json (small: the series and VTK files are left out). With these a
# clean checkout on another machine resumes the study where it stood: paper_study_run.sh copies
# them back before it starts. Then scripts/paper_study_page.py rewrites the page's tables and
# figures of the drops from them.
set -euo pipefail
cd "$(dirname "$0")/.."
SRC=runs/paper-study
DST=docs/paper-study/run
mkdir -p "$DST/samples" "$DST/cases"
cp "$SRC/sweep.toml" "$DST/"
for s in "$SRC"/samples/*.sample; do
  [ -f "$s" ] && cp -u "$s" "$DST/samples/"
done
n=0
for d in "$SRC"/cases/*/; do
  c=$(basename "$d")
  case "$c" in *.partial) continue ;; esac
  if [ -f "$d/summary.json" ]; then
    mkdir -p "$DST/cases/$c"
    cp -u "$d/summary.json" "$DST/cases/$c/"
    n=$((n + 1))
  fi
done
if [ -f "$SRC/fig9/TA3b/summary.json" ]; then
  mkdir -p "$DST/fig9/TA3b"
  cp -u "$SRC/fig9/TA3b/summary.json" "$DST/fig9/TA3b/"
fi
echo "synced $n finished cases and $(ls "$DST"/samples | wc -l) samples into $DST"
# The page's tables and figures of the drops, from what was just copied.
python3 scripts/paper_study_page.py
