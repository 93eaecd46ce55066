#!/usr/bin/env python3
"""Loose random packings for the wide-size-ratio benchmarks (docs/performance.md, "Wide size
ratios"): CSV files `id,x,y,z,radius` (m) that `grainfall import --format csv` reads.

    python3 benches/wide-sizes/make_packings.py OUTDIR

writes, into OUTDIR, with Python's own Mersenne Twister (the same files on any machine):

- bimodal.csv: 12,000 spheres of 1.5 mm and 32 of 12 mm (diameter ratio 8, as issue 26 measured);
- lognormal.csv: 12,032 spheres, diameters lognormal by number, d50 1.5 mm, spread (sigma of
  ln d) 0.3, truncated at d50 exp(+-3 x 0.3) = 0.61-3.69 mm (grainfall's default limits);
- mono.csv: 12,032 spheres of 1.5 mm;

each placed at random without overlap (random sequential addition, largest first) in a box of
50 x 50 mm and the height that gives a solid fraction of 0.3, with a random velocity (each
component uniform in +-0.05 m/s), so that the spheres collide and the lists are rebuilt:
a stirred loose packing, not a settled pile. OUTDIR/containers.txt has each file's box (W,D,H
in mm) for `--container-mm`. About 10 s per file.
"""
import math
import random
import sys

W_MM = 50.0
FRACTION = 0.3
GAP = 1e-6  # m: the spheres start apart
V_MAX = 0.05  # m/s, each velocity component


def diameters(kind, rng):
    if kind == "bimodal":
        return [12e-3] * 32 + [1.5e-3] * 12000
    if kind == "mono":
        return [1.5e-3] * 12032
    if kind == "lognormal":
        d50, s = 1.5e-3, 0.3
        lo, hi = d50 * math.exp(-3 * s), d50 * math.exp(3 * s)
        out = []
        while len(out) < 12032:
            d = d50 * math.exp(rng.gauss(0.0, s))
            if lo <= d <= hi:
                out.append(d)
        return out
    raise SystemExit(f"unknown kind {kind}")


def place(ds, rng):
    ds = sorted(ds, reverse=True)
    w = W_MM * 1e-3
    solid = sum(math.pi / 6 * d**3 for d in ds)
    h = solid / (FRACTION * w * w)
    # Spheres above the 99th percentile of size are few: checked one by one; the rest in a
    # hash grid of the largest of them.
    cut = sorted(ds)[int(0.99 * (len(ds) - 1))]
    cell = cut
    grid = {}
    large = []
    placed = []
    for d in ds:
        r = d / 2
        for _ in range(200000):
            p = (rng.uniform(r, w - r), rng.uniform(r, w - r), rng.uniform(r, h - r))
            ok = all(
                (p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 + (p[2] - q[2]) ** 2 >= (r + rq + GAP) ** 2
                for q, rq in large
            )
            if ok:
                c = tuple(int(p[k] / cell) for k in range(3))
                for dx in (-1, 0, 1):
                    for dy in (-1, 0, 1):
                        for dz in (-1, 0, 1):
                            for q, rq in grid.get((c[0] + dx, c[1] + dy, c[2] + dz), ()):
                                if (p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 + (p[2] - q[2]) ** 2 < (
                                    r + rq + GAP
                                ) ** 2:
                                    ok = False
                                    break
                            if not ok:
                                break
                        if not ok:
                            break
                    if not ok:
                        break
            if ok:
                break
        else:
            raise SystemExit(f"could not place a sphere of {d * 1e3:.3f} mm")
        if d > cut:
            large.append((p, r))
        else:
            grid.setdefault(tuple(int(p[k] / cell) for k in range(3)), []).append((p, r))
        placed.append((p, r))
    return placed, h


def main():
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    out = sys.argv[1]
    boxes = []
    for seed, kind in enumerate(["bimodal", "lognormal", "mono"], start=1):
        rng = random.Random(seed)
        spheres, h = place(diameters(kind, rng), rng)
        # Height rounded up to 0.1 mm so the container holds every sphere.
        h_mm = math.ceil(h * 1e4) / 10
        with open(f"{out}/{kind}.csv", "w") as f:
            f.write("id,x,y,z,radius,vx,vy,vz\n")
            for k, (p, r) in enumerate(spheres):
                v = [rng.uniform(-V_MAX, V_MAX) for _ in range(3)]
                f.write(
                    f"{k + 1},{p[0]:.17g},{p[1]:.17g},{p[2]:.17g},{r:.17g},"
                    f"{v[0]:.17g},{v[1]:.17g},{v[2]:.17g}\n"
                )
        boxes.append(f"{kind} {W_MM:g},{W_MM:g},{h_mm:g}")
        print(f"{kind}: {len(spheres)} spheres, box {W_MM:g} x {W_MM:g} x {h_mm:g} mm")
    with open(f"{out}/containers.txt", "w") as f:
        f.write("\n".join(boxes) + "\n")


if __name__ == "__main__":
    main()
