#!/usr/bin/env python3
"""The paper's conclusions 2-5 (spec section 7) checked on the whole study's drops, with scatter.

usage: scripts/paper_study_conclusions.py [CASES_DIR]   (default: docs/paper-study/run/cases)

Reads every finished case's summary.json (`T<sample><beta number><height letter>[.rN]`, as
scenarios/sweeps/paper-study.toml names them) and prints a Markdown table: per conclusion the
claim, the numbers and a verdict, or what it still waits for. Conclusions 1 (the match with the
experiments), 6 (coordination, from the series files) and 7 (restitution, `grainfall
restitution`) are not read from summaries and are left to the page.

The scatter: the study drops three packings (seeds) of each sample at 225, 425 and 800 mm, so
there each point is a mean of three with the SD between them; elsewhere a point is one drop,
and its SD is taken as the pooled SD between packings of the replicated heights (sigma). A
difference of two points is *resolved* when it exceeds twice its own SD (sigma times
sqrt(1/n1 + 1/n2)). The rules, stated so that the verdict cannot be chosen after the fact:

- 2 (h_f rises with beta for h0 <= 225 mm): at 100, 150 and 225 mm, h_f(0.005) - h_f(0.0005)
  resolved and positive, and no step between neighbouring betas a resolved fall. Shown if so at
  every height of both samples, partly if at some.
- 3 (425-800 mm: rises for 0.0005-0.002, changes only slightly for 0.002-0.005; beta hardly
  matters from 1000 mm): at 425 and 800 mm the rise 0.0005 -> 0.002 resolved and larger than
  twice the change 0.002 -> 0.005; at 1000 and 1200 mm the range over the five betas not
  resolved (below 2 sigma sqrt(2)) or below a third of the range at 225 mm.
- 4 (for a beta, h_f rises with h0 to a maximum, then falls slightly): over the eight heights,
  the highest h_f at neither the lowest nor the highest height, and the fall from it to 1200 mm
  smaller than the rise to it from 100 mm.
- 5 (the kinetic energy's peak falls as beta rises; the spheres spread more): at every height,
  the peak kinetic energy falls at every step of beta, and the potential energy at the first
  floor contact (the spread sample's upper spheres still high) rises from 0.0005 to 0.005.
"""

import json
import math
import os
import re
import statistics
import sys

BETAS = [0.0005, 0.001, 0.002, 0.003, 0.005]
HEIGHTS = {"a": 225, "b": 425, "c": 800, "d": 100, "e": 150, "f": 600, "g": 1000, "h": 1200}
SAMPLES = {"A": "SA (aluminium)", "S": "SS (steel)"}
SCATTER = "the scatter between packings (no replicated point yet)"


def load(cases_dir):
    """{(sample, beta, h0): [summary, ...]} over the finished cases."""
    out = {}
    name = re.compile(r"^T([AS])([1-5])([a-h])(?:\.r([23]))?$")
    for c in sorted(os.listdir(cases_dir)):
        m = name.match(c)
        path = os.path.join(cases_dir, c, "summary.json")
        if not m or not os.path.isfile(path):
            continue
        with open(path) as f:
            s = json.load(f)
        key = (m.group(1), BETAS[int(m.group(2)) - 1], HEIGHTS[m.group(3)])
        out.setdefault(key, []).append(s)
    return out


def pooled_sd(runs, field):
    """SD between packings pooled over every point with two or more runs, and its points."""
    ss, dof, n = 0.0, 0, 0
    for v in runs.values():
        x = [s[field] for s in v]
        if len(x) > 1:
            m = sum(x) / len(x)
            ss += sum((y - m) ** 2 for y in x)
            dof += len(x) - 1
            n += 1
    return (math.sqrt(ss / dof) if dof else None), n


class Points:
    def __init__(self, runs, sample, field, sigma):
        self.runs, self.sample, self.field, self.sigma = runs, sample, field, sigma

    def get(self, beta, h0):
        v = self.runs.get((self.sample, beta, h0))
        if not v:
            return None
        return statistics.fmean(s[self.field] for s in v), len(v)

    def diff(self, b1, h1, b2, h2):
        """(value 2 - value 1, its SD) or None where a point is missing."""
        p, q = self.get(b1, h1), self.get(b2, h2)
        if p is None or q is None:
            return None
        sd = self.sigma * math.sqrt(1 / p[1] + 1 / q[1]) if self.sigma else float("nan")
        return q[0] - p[0], sd


def resolved(d):
    """Whether difference d exceeds twice its SD; None without a scatter to judge by."""
    if d is None or math.isnan(d[1]):
        return None
    return abs(d[0]) > 2 * d[1]


def fmt(d):
    if d is None:
        return "–"
    return f"{d[0]:+.2f}" + (" (no SD yet)" if math.isnan(d[1]) else f" ± {d[1]:.2f}")


def missing(runs, sample, keys):
    return [k for k in keys if (sample, *k) not in runs]


def verdict(oks):
    """shown / partly / not shown over the checks that could be made."""
    if not oks:
        return None
    if all(oks):
        return "shown"
    return "partly" if any(oks) else "not shown"


def main():
    cases = sys.argv[1] if len(sys.argv) > 1 else "docs/paper-study/run/cases"
    runs = load(cases)
    n = sum(len(v) for v in runs.values())
    sig_h, pts = pooled_sd(runs, "h_f_mm")
    # Each sample's own pooled SD, for the reader; the rules judge by the SD of both.
    own = []
    for smp in SAMPLES:
        sd, k = pooled_sd({key: v for key, v in runs.items() if key[0] == smp}, "h_f_mm")
        if sd:
            own.append(f"S{smp} {sd:.2f} mm over {k}")
    print(f"{n} finished drops in {cases}; SD of h_f between packings, pooled over {pts} "
          f"replicated points: " + (f"{sig_h:.2f} mm" if sig_h else "none yet")
          + (f" ({', '.join(own)})" if own else "") + "\n")
    print("| conclusion | sample | grainfall (mm or J; differences ± their SD) | verdict |")
    print("|---|---|---|---|")
    for smp, label in SAMPLES.items():
        hf = Points(runs, smp, "h_f_mm", sig_h)
        # 2
        parts, oks, wait = [], [], []
        for h in (100, 150, 225):
            need = missing(runs, smp, [(b, h) for b in BETAS])
            if need:
                wait.append(f"{h} mm: {len(need)} of 5 betas")
                continue
            rise = hf.diff(0.0005, h, 0.005, h)
            steps = [hf.diff(BETAS[i], h, BETAS[i + 1], h) for i in range(4)]
            falls = sum(1 for s in steps if resolved(s) and s[0] < 0)
            if resolved(rise) is None:
                wait.append(SCATTER)
            else:
                oks.append(resolved(rise) and rise[0] > 0 and falls == 0)
            parts.append(f"{h} mm: {fmt(rise)} from 0.0005 to 0.005, {falls} resolved falls")
        row(2, label, parts, oks, wait)
        # 3
        parts, oks, wait = [], [], []
        for h in (425, 800):
            need = missing(runs, smp, [(b, h) for b in (0.0005, 0.002, 0.005)])
            if need:
                wait.append(f"{h} mm: {len(need)} of 3 betas")
                continue
            lo, hi = hf.diff(0.0005, h, 0.002, h), hf.diff(0.002, h, 0.005, h)
            if resolved(lo) is None:
                wait.append(SCATTER)
            else:
                oks.append(resolved(lo) and lo[0] > 0 and abs(hi[0]) < lo[0] / 2)
            parts.append(f"{h} mm: {fmt(lo)} (0.0005→0.002), {fmt(hi)} (0.002→0.005)")
        r225 = [hf.get(b, 225) for b in BETAS]
        range225 = (max(p[0] for p in r225) - min(p[0] for p in r225)) if all(r225) else None
        for h in (1000, 1200):
            need = missing(runs, smp, [(b, h) for b in BETAS])
            if need:
                wait.append(f"{h} mm: {len(need)} of 5 betas")
                continue
            v = [hf.get(b, h)[0] for b in BETAS]
            rng = max(v) - min(v)
            small = (sig_h is not None and rng < 2 * sig_h * math.sqrt(2)) or (
                range225 is not None and rng < range225 / 3)
            oks.append(small)
            parts.append(f"{h} mm: range over beta {rng:.2f}" + (
                f" (225 mm: {range225:.2f})" if range225 is not None else ""))
        row(3, label, parts, oks, wait)
        # 4
        parts, oks, wait = [], [], []
        order = sorted(HEIGHTS.values())
        for b in BETAS:
            need = missing(runs, smp, [(b, h) for h in order])
            if need:
                wait.append(f"beta {b}: {len(need)} of 8 heights")
                continue
            v = [hf.get(b, h)[0] for h in order]
            k = max(range(len(v)), key=v.__getitem__)
            ok = 0 < k < len(v) - 1 and (v[k] - v[-1]) < (v[k] - v[0])
            oks.append(ok)
            parts.append(f"beta {b}: highest {v[k]:.2f} at {order[k]} mm, "
                         f"{v[-1] - v[k]:+.2f} to 1200 mm")
        row(4, label, parts, oks, wait)
        # 5
        parts, oks, wait = [], [], []
        ke = Points(runs, smp, "max_kinetic_j", None)
        pe = Points(runs, smp, "potential_at_first_contact_j", None)
        for h in order:
            need = missing(runs, smp, [(b, h) for b in BETAS])
            if need:
                wait.append(f"{h} mm: {len(need)} of 5")
                continue
            k = [ke.get(b, h)[0] for b in BETAS]
            p = [pe.get(b, h)[0] for b in BETAS]
            ok = all(k[i + 1] < k[i] for i in range(4)) and p[-1] > p[0]
            oks.append(ok)
            parts.append(f"{h} mm: peak KE {k[0]:.2f} → {k[-1]:.2f} J, "
                         f"PE at first contact {p[0]:.2f} → {p[-1]:.2f} J")
        row(5, label, parts, oks, wait)


def row(k, label, parts, oks, wait):
    v = verdict(oks)
    words = "; ".join(parts)
    if wait:
        wait = list(dict.fromkeys(wait))
        words += ("; " if parts else "") + "waiting for " + ", ".join(wait)
        v = f"{v} so far" if v else "not yet"
    print(f"| {k} | {label} | {words} | {v} |")


if __name__ == "__main__":
    main()
