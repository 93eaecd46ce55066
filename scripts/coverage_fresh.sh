#!/bin/sh
# Regenerates tests/data/coverage/fresh/results.csv, the fresh-design drops of
# tests/calibration_coverage.rs: a 3 x 3 grid of (beta, friction) from 15, 40 and 80 mm on 60
# packings of tests/data/coverage/sample.toml (seeds 34 ... 93), two per data set:
# 1620 drops and 60 preparations, about 90 minutes of CPU, two at a time under nice. The drops
# are deterministic, so the table comes back bit for bit (wall-clock columns aside). Run from
# the repository root after `cargo build --release`; GRAINFALL names another binary (a copy,
# so that a rebuild meanwhile cannot pull it away). The sweep resumes if killed.
set -e
out=${1:-runs/coverage-fresh}
nice "${GRAINFALL:-target/release/grainfall}" sweep tests/data/coverage/fresh/sweep.toml --out "$out" --jobs 2
cp "$out/results.csv" tests/data/coverage/fresh/results.csv
echo "wrote tests/data/coverage/fresh/results.csv from $out"
