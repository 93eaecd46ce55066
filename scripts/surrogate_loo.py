#!/usr/bin/env python3
"""Leave-one-out error of candidate surrogates on the demo's calibration drops
(docs/calibration/demo/: 13 design points x 100 and 225 mm x 2 packings), as
docs/validation.md quotes it: the plane, the plane with the cross term, the quadratic without
it, the full quadratic (each least squares weighted by the replicates, as
src/analysis/posterior.rs fits them) and a squared-exponential Gaussian process (amplitude the
data's variance, noise the scatter of a two-packing mean, three length scales in box units).
Needs numpy.

    python3 scripts/surrogate_loo.py
"""
import csv
import json
import math
import re

import numpy as np

DIR = "docs/calibration/demo"


def main():
    state = json.load(open(f"{DIR}/calibration-state.json"))
    pts = state["design"]["points"]
    pr = state["priors"]
    data = {}
    for r in csv.DictReader(open(f"{DIR}/design-results.csv")):
        k = int(re.match(r"TD(\d+)", r["test"]).group(1)) - 1
        data.setdefault((k, float(r["h0_mm"])), []).append(float(r["h_f_mm"]))

    def unit(p):
        return [(math.log(p[0] / pr[0]["lo"])) / math.log(pr[0]["hi"] / pr[0]["lo"]),
                (p[1] - pr[1]["lo"]) / (pr[1]["hi"] - pr[1]["lo"])]

    def feats(u, kind):
        x, y = u[0] - 0.5, u[1] - 0.5
        return {"plane": [1, x, y], "plane+xy": [1, x, y, x * y],
                "quadratic without xy": [1, x, y, x * x, y * y],
                "quadratic": [1, x, y, x * x, x * y, y * y]}[kind]

    for h in sorted({h for (_, h) in data}):
        ks = sorted(k for (k, hh) in data if hh == h)
        u = np.array([unit(pts[k]) for k in ks])
        y = np.array([np.mean(data[(k, h)]) for k in ks])
        w = np.array([len(data[(k, h)]) for k in ks])
        sd = math.sqrt(sum(np.var(data[(k, h)], ddof=1) for k in ks) / len(ks))
        print(f"h0 = {h:g} mm: {len(ks)} points, scatter between packings {sd:.3f} mm")
        for kind in ["plane", "plane+xy", "quadratic without xy", "quadratic"]:
            a = np.array([feats(p, kind) for p in u])
            res = []
            for i in range(len(ks)):
                m = np.arange(len(ks)) != i
                c = np.linalg.lstsq(a[m] * np.sqrt(w[m])[:, None], y[m] * np.sqrt(w[m]),
                                    rcond=None)[0]
                res.append(y[i] - a[i] @ c)
            print(f"  {kind}: leave-one-out RMS {math.sqrt(np.mean(np.square(res))):.3f} mm")
        for ell in [0.3, 0.5, 1.0]:
            res = []
            for i in range(len(ks)):
                m = np.arange(len(ks)) != i

                def k(a, b):
                    d2 = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=2)
                    return np.var(y[m]) * np.exp(-0.5 * d2 / ell ** 2)

                mu = y[m].mean()
                kmm = k(u[m], u[m]) + np.eye(m.sum()) * sd ** 2 / 2
                res.append(y[i] - (mu + k(u[i:i + 1], u[m])[0] @ np.linalg.solve(kmm, y[m] - mu)))
            print(f"  GP, length {ell}: leave-one-out RMS {math.sqrt(np.mean(np.square(res))):.3f} mm")


if __name__ == "__main__":
    main()
