#!/usr/bin/env python3
"""Estimates how long the paper's 80 drops take with `grainfall sweep --jobs 2` on this machine.

usage: scripts/paper_sweep_estimate.py RUN_DIR/summary.json [...]

Give it the summary.json of full-size drops run on one thread each, two side by side (as
`sweep --jobs 2` runs them). For each beta it takes the mean rate (particle-steps per second)
of the drops given with that beta (interpolating linearly in beta where none was given). The
steps of each of the 80 drops come from the aluminium sweep's counts at h0 = 225 and 1000 mm
(README, "The aluminium sweep at full size"), interpolated linearly in h0 and extended to 100,
150 and 1200 mm; both samples are counted alike. Core time is steps x particles / rate; the
estimate is half the total (two cores), with no allowance for the last drop running alone.
"""

import json
import sys

# Steps (thousands) of the aluminium sweep, by beta: at h0 = 225 mm (TA*a) and 1000 mm (TA*g).
STEPS_225 = {0.0005: 662.5, 0.001: 615.5, 0.002: 536.0, 0.003: 498.0, 0.005: 494.5}
STEPS_1000 = {0.0005: 1222.0, 0.001: 1164.5, 0.002: 1170.5, 0.003: 1135.5, 0.005: 1138.0}
HEIGHTS_MM = [100, 150, 225, 425, 600, 800, 1000, 1200]
PARTICLES = 6000


def steps(beta, h0_mm):
    a, g = STEPS_225[beta], STEPS_1000[beta]
    return 1e3 * (a + (h0_mm - 225.0) / 775.0 * (g - a))


def main(paths):
    if not paths:
        sys.exit(__doc__)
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
        model = steps(beta, d["h0_mm"]) if beta in STEPS_225 else float("nan")
        print(
            f"{d['test']}: {d['steps']} steps in {d['wall_clock_s']:.1f} s, {rate:.3e} "
            f"particle-steps/s; the step rule gives {model:.0f} ({100 * (model / d['steps'] - 1):+.1f}%)"
        )
    known = sorted((b, sum(r) / len(r)) for b, r in rates.items())
    if not known:
        sys.exit("no drops given")

    def rate_at(beta):
        for (b0, r0), (b1, r1) in zip(known, known[1:]):
            if b0 <= beta <= b1:
                return r0 + (r1 - r0) * (beta - b0) / (b1 - b0)
        return known[0][1] if beta < known[0][0] else known[-1][1]

    core_s = 0.0
    total = 0.0
    for beta in STEPS_225:
        r = rate_at(beta)
        print(f"beta {beta}: {r:.3e} particle-steps/s per drop")
        for h in HEIGHTS_MM:
            s = 2 * steps(beta, h) * PARTICLES  # two samples
            total += s
            core_s += s / r
    print(f"80 drops: {total:.3e} particle-steps, {core_s:.0f} core-seconds, "
          f"{core_s / 2 / 3600:.2f} h on two cores")


if __name__ == "__main__":
    main(sys.argv[1:])
