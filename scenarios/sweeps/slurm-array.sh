#!/bin/bash
# The paper's 80 drops as a Slurm job array, every task writing into one shared folder.
# Copy this file, set the paths, and submit it from the grainfall checkout:
#
#   sbatch scenarios/sweeps/slurm-array.sh
#
# Tasks start at once and coordinate through lock files in the folder: the first task to need a
# sample prepares it (samples/NAME.sample.lock) while the others wait for it; each case is
# claimed by the task running it (cases/NAME.partial/claim.lock). A task that dies (node failure,
# time limit, scancel) stops refreshing its lock's heartbeat; after GRAINFALL_LOCK_STALE_S seconds
# (default 300) another task needing that sample or case takes it over and continues from its
# checkpoint. Resubmitting the same array (or some of its indices) redoes only what is missing.
#
# The array's range is the sweep's case indices: 0 to (cases - 1); paper.toml has 80. With
# seeds = [...] in the sweep file, every seed adds as many cases again (seed by seed: the first
# seed's cases are 0-79, the second's 80-159, ...).
#
#SBATCH --job-name=grainfall-paper
#SBATCH --array=0-79
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=24:00:00
#SBATCH --output=logs/grainfall-%A_%a.out

set -euo pipefail

SWEEP=scenarios/sweeps/paper.toml     # the sweep file (80 cases: indices 0-79)
OUT=/shared/$USER/paper               # one folder on a file system every node sees
GRAINFALL=./target/release/grainfall  # built once: cargo build --release

# Seconds after which a lock whose heartbeat stopped is taken over (heartbeats every 30 s at
# most). Keep it well above the file system's attribute caching (NFS: up to 60 s).
export GRAINFALL_LOCK_STALE_S=300

mkdir -p logs
# Each task checkpoints every 10 minutes of wall time; a task killed at its time limit loses at
# most that much. One thread per case: the array's parallelism is the tasks.
"$GRAINFALL" sweep "$SWEEP" --out "$OUT" --case "$SLURM_ARRAY_TASK_ID" --threads 1 \
    --checkpoint-every-s 600

# The task that finishes the sweep's last case writes $OUT/results.csv; until then (or to see
# what is missing) run: grainfall collect $OUT
