#!/usr/bin/env python3
"""How far along the sphere order a pile's neighbour pairs reach, for several orders.

    grainfall export target/grainfall-bench/pile-48000-ramp.sample --format csv --out p.csv
    benches/pile/curve_distances.py p.csv [morton hilbert lex]

For each order: the pairs whose centres lie within 1.1 largest diameters (about the engine's
list), numbered as the order numbers the spheres, and the share of pairs whose two spheres lie
more than D places apart (D = 256 to 16384), the largest such distance and its mean. A pair
whose spheres lie far apart is one whose second sphere's data and whose records the kernel and
the gather find outside the caches near the core. `morton` is the engine's renumbering
(`Pipeline::reorder`: cells of one largest diameter, x in the lowest bit); `hilbert` the Hilbert
curve over the same cells; `lex` slabs across the longest axis, the shortest axis fastest (the
order with the smallest largest distance for a flat pile). Needs numpy and scipy.
"""
import sys

import numpy as np
from scipy.spatial import cKDTree


def spread(x):
    """21 bits of each value, spread to every third bit."""
    x = x.astype(np.uint64)
    out = np.zeros_like(x)
    for b in range(21):
        out |= ((x >> np.uint64(b)) & np.uint64(1)) << np.uint64(3 * b)
    return out


def morton(q, ext):
    return spread(q[:, 0]) | (spread(q[:, 1]) << np.uint64(1)) | (spread(q[:, 2]) << np.uint64(2))


def hilbert(q, ext, bits=21):
    """Skilling's transpose algorithm (AIP Conf. Proc. 707, 381, 2004), on all spheres at once."""
    x = [q[:, k].astype(np.int64).copy() for k in range(3)]
    m = 1 << (bits - 1)
    b = m
    while b > 1:
        p = b - 1
        for i in range(3):
            hit = (x[i] & b) != 0
            x[0] = np.where(hit, x[0] ^ p, x[0])
            t = np.where(hit, 0, (x[0] ^ x[i]) & p)
            x[0] ^= t
            x[i] ^= t
        b >>= 1
    for i in range(1, 3):
        x[i] ^= x[i - 1]
    t = np.zeros_like(x[0])
    b = m
    while b > 1:
        t = np.where((x[2] & b) != 0, t ^ (b - 1), t)
        b >>= 1
    for i in range(3):
        x[i] ^= t
    h = np.zeros(len(q), dtype=np.uint64)
    for k in range(bits - 1, -1, -1):
        for i in range(3):
            h = (h << np.uint64(1)) | ((x[i] >> k) & 1).astype(np.uint64)
    return h


def lex(q, ext):
    s = np.argsort(-ext, kind="stable")
    return ((q[:, s[0]] * ext[s[1]] + q[:, s[1]]) * ext[s[2]] + q[:, s[2]]).astype(np.uint64)


ORDERS = {"morton": morton, "hilbert": hilbert, "lex": lex}


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    names = sys.argv[2:] or list(ORDERS)
    for name in names:
        if name not in ORDERS:
            sys.exit(f"unknown order {name!r} (allowed: {', '.join(ORDERS)})")
    d = np.genfromtxt(sys.argv[1], delimiter=",", skip_header=1, usecols=(1, 2, 3, 4))
    p, r = d[:, :3], d[:, 3]
    cell = 2 * r.max()
    q = ((p - p.min(0)) / cell).astype(np.int64)
    ext = q.max(0) + 1
    pairs = cKDTree(p).query_pairs(1.1 * cell, output_type="ndarray")
    print(f"{len(p)} spheres, {ext[0]} x {ext[1]} x {ext[2]} cells, "
          f"{len(pairs) / len(p):.2f} pairs per sphere")
    for name in names:
        key = ORDERS[name](q, ext)
        order = np.lexsort((np.arange(len(p)), key))
        rank = np.empty(len(p), np.int64)
        rank[order] = np.arange(len(p))
        dist = np.abs(rank[pairs[:, 0]] - rank[pairs[:, 1]])
        shares = " ".join(f">{k}: {(dist > k).mean():.3f}" for k in (256, 1024, 2048, 4096, 8192, 16384))
        print(f"{name:8s} {shares} | largest {dist.max()}, mean {dist.mean():.0f}")


if __name__ == "__main__":
    main()
