#!/bin/sh
# Regenerates tests/data/coverage/results.csv, the real drops behind tests/calibration_coverage.rs:
# the 225 drops of tests/data/coverage/sweep.toml, one at a time under nice (about 13 minutes
# of CPU on an AMD EPYC core). The drops are deterministic, so the table comes back bit for bit
# (wall-clock columns aside). Run from the repository root after `cargo build --release`;
# GRAINFALL names another binary (a copy, so that a rebuild meanwhile cannot pull it away).
set -e
out=${1:-runs/coverage-table}
nice "${GRAINFALL:-target/release/grainfall}" sweep tests/data/coverage/sweep.toml --out "$out" --jobs 1
cp "$out/results.csv" tests/data/coverage/results.csv
echo "wrote tests/data/coverage/results.csv from $out"
