#!/usr/bin/env python3
"""Estimates how long the paper's 80 drops take with `grainfall sweep --jobs 2` on this machine.

usage: scripts/paper_sweep_estimate.py [--results RESULTS.csv] RUN_DIR/summary.json [...]

Give it the summary.json of full-size drops run on one thread each, two side by side (as
`sweep --jobs 2` runs them). For each beta it takes the mean rate (particle-steps per second)
of the drops given with that beta (interpolating linearly in beta where none was given). The
steps of each of the 80 drops are those the study took (`docs/paper-study/results.csv`, the
first replicate of each named test: the same bits on every machine), or those of RESULTS.csv;
where that file is absent, the aluminium sweep's counts at h0 = 225 and 1000 mm (README, "The
aluminium sweep at full size"), interpolated linearly in h0 and extended to 100, 150 and 1200
mm, both samples counted alike (1.7% fewer steps than the study took). Core time is steps x
particles / rate; the estimate is half the total (two cores), with no allowance for the last
drop running alone.
"""

import csv
import json
import os
import sys

# Steps (thousands) of the aluminium sweep, by beta: at h0 = 225 mm (TA*a) and 1000 mm (TA*g).
STEPS_225 = {0.0005: 662.5, 0.001: 615.5, 0.002: 536.0, 0.003: 498.0, 0.005: 494.5}
STEPS_1000 = {0.0005: 1222.0, 0.001: 1164.5, 0.002: 1170.5, 0.003: 1135.5, 0.005: 1138.0}
HEIGHTS_MM = [100, 150, 225, 425, 600, 800, 1000, 1200]
PARTICLES = 6000
RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "docs", "paper-study",
                       "results.csv")


def steps(beta, h0_mm):
    a, g = STEPS_225[beta], STEPS_1000[beta]
    return 1e3 * (a + (h0_mm - 225.0) / 775.0 * (g - a))


def study_steps(path):
    """(material, beta, h0_mm, steps) of each of the 80 named tests in a study's results.csv,
    or None where there is no such file."""
    if not os.path.exists(path):
        return None
    try:
        with open(path, newline="") as f:
            rows = [r for r in csv.DictReader(f) if r.get("replicate", "1") == "1"]
        drops = [(r["material"], float(r["beta"]), float(r["h0_mm"]), int(r["steps"]))
                 for r in rows]
    except (OSError, ValueError, KeyError, TypeError) as e:
        sys.exit(f"{path}: not a study's results.csv ({type(e).__name__}: {e})")
    if len(drops) != 80:
        sys.exit(f"{path}: {len(drops)} named tests (first replicates), not the paper's 80")
    return drops


def main(args):
    results = RESULTS
    if args[:1] == ["--results"]:
        if len(args) < 2:
            sys.exit(__doc__)
        results, args = args[1], args[2:]
        if not os.path.exists(results):
            sys.exit(f"{results}: no such file")
    paths = args
    if not paths:
        sys.exit(__doc__)
    drops = study_steps(results)
    rates = {}
    for p in paths:
        try:
            with open(p) as f:
                d = json.load(f)
            rate = d["steps"] * d["particles"] / d["wall_clock_s"]
            beta = d["beta"]
            d["test"], d["h0_mm"]
        except (OSError, ValueError, KeyError, TypeError, ZeroDivisionError) as e:
            sys.exit(f"{p}: not a drop's summary.json ({type(e).__name__}: {e})")
        rates.setdefault(beta, []).append(rate)
        if drops is None:
            model = steps(beta, d["h0_mm"]) if beta in STEPS_225 else float("nan")
            what = "the step rule gives"
        else:
            took = [n for m, b, h, n in drops
                    if (m, b, h) == (d.get("material"), beta, d["h0_mm"])]
            model = took[0] if took else float("nan")
            what = "the study's test took"
        print(
            f"{d['test']}: {d['steps']} steps in {d['wall_clock_s']:.1f} s, {rate:.3e} "
            f"particle-steps/s; {what} {model:.0f} ({100 * (model / d['steps'] - 1):+.1f}%)"
        )
    known = sorted((b, sum(r) / len(r)) for b, r in rates.items())
    if not known:
        sys.exit("no drops given")

    def rate_at(beta):
        for (b0, r0), (b1, r1) in zip(known, known[1:]):
            if b0 <= beta <= b1:
                return r0 + (r1 - r0) * (beta - b0) / (b1 - b0)
        return known[0][1] if beta < known[0][0] else known[-1][1]

    for beta in STEPS_225:
        print(f"beta {beta}: {rate_at(beta):.3e} particle-steps/s per drop")
    if drops is None:
        print(f"steps: the step rule ({results} absent)")
        # Two samples, counted alike.
        drops = [(m, b, h, steps(b, h)) for b in STEPS_225 for h in HEIGHTS_MM
                 for m in ("aluminium", "steel")]
    else:
        print(f"steps: the study's own, from {os.path.relpath(results)}")
    total = sum(n for *_, n in drops) * PARTICLES
    core_s = sum(n * PARTICLES / rate_at(b) for _, b, _, n in drops)
    print(f"80 drops: {total:.3e} particle-steps, {core_s:.0f} core-seconds, "
          f"{core_s / 2 / 3600:.2f} h on two cores")


if __name__ == "__main__":
    main(sys.argv[1:])
