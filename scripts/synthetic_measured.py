#!/usr/bin/env python3
"""Synthetic measurements from a sweep made at a known truth (docs/validation.md,
"Calibration of several parameters"): per material and drop height, the mean of the
sweep's replicate drops plus Gaussian noise of a stated SD, with that SD combined with the
replicates' own scatter (the SD of a mean of n packings) as the measured SD.

    python3 scripts/synthetic_measured.py runs/demo-calib-truth/results.csv \
        --noise-mm 0.2 --noise-packing 0.002 --seed 29 > docs/calibration/measured.csv
"""
import argparse
import csv
import math
import random
import statistics
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="results.csv of the truth's sweep")
    ap.add_argument("--noise-mm", type=float, default=0.2, help="noise SD of h_f, mm")
    ap.add_argument("--noise-packing", type=float, default=0.002,
                    help="noise SD of the packing fraction")
    ap.add_argument("--seed", type=int, default=29, help="seed of the noise")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    groups = {}
    with open(a.results, newline="") as f:
        for row in csv.DictReader(f):
            key = (row["material"], float(row["h0_mm"]))
            groups.setdefault(key, []).append(row)
    out = csv.writer(sys.stdout, lineterminator="\n")
    out.writerow(["material", "h0_mm", "h_f_mm", "sd_mm", "packing_fraction",
                  "packing_fraction_sd"])
    for (material, h0), rows in sorted(groups.items()):
        values = []
        for col, noise in (("h_f_mm", a.noise_mm), ("packing_fraction", a.noise_packing)):
            v = [float(r[col]) for r in rows]
            n = len(v)
            scatter = statistics.stdev(v) if n > 1 else 0.0
            sd = math.sqrt(noise ** 2 + scatter ** 2 / n)
            values += [round(statistics.fmean(v) + rng.gauss(0.0, noise), 4), round(sd, 4)]
        out.writerow([material, f"{h0:g}"] + values)


if __name__ == "__main__":
    main()
