#!/bin/sh
# Regenerates tests/data/coverage/truths.csv, the measured samples of tests/calibration_coverage.rs:
# 30 fresh packings of tests/data/coverage/sample.toml (seeds 4 ... 33), the k-th (k = 0 ... 29)
# dropped from 15, 40 and 80 mm at grid point 1 + (7 k mod 25) of tests/data/coverage/sweep.toml
# (7 is prime to 25, so the 30 truths cover all 25 points, five twice), one sweep per packing:
# 90 drops and 30 preparations, about 8 minutes of CPU, one at a time under nice. Deterministic,
# as the table (scripts/coverage_table.sh). Run from the repository root after
# `cargo build --release`; GRAINFALL names another binary.
set -e
out=${1:-runs/coverage-truths}
gf=${GRAINFALL:-target/release/grainfall}
mkdir -p "$out/sweeps"
root=$(pwd)
first=1
for k in $(seq 0 29); do
    p=$(( (7 * k) % 25 ))
    beta=$(echo "0.0005 0.001 0.002 0.004 0.008" | cut -d' ' -f$(( p / 5 + 1 )))
    mu=$(echo "0.1 0.2 0.3 0.4 0.5" | cut -d' ' -f$(( p % 5 + 1 )))
    seed=$(( 4 + k ))
    cat > "$out/sweeps/R$k.toml" <<TOML
name = "coverage-truth-$k"
prefix = "R$k"
damping = "paper"
betas = [$beta]
frictions = [$mu]
h0_mm = [15.0, 40.0, 80.0]
seeds = [$seed]

[[samples]]
name = "P"
scenario = "$root/tests/data/coverage/sample.toml"
TOML
    nice "$gf" sweep "$out/sweeps/R$k.toml" --out "$out/R$k" --jobs 1
    if [ $first = 1 ]; then
        cp "$out/R$k/results.csv" "$out/truths.csv"
        first=0
    else
        tail -n +2 "$out/R$k/results.csv" >> "$out/truths.csv"
    fi
done
cp "$out/truths.csv" tests/data/coverage/truths.csv
echo "wrote tests/data/coverage/truths.csv from $out"
