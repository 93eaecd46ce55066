#!/usr/bin/env python3
"""Puts the figures a study machine drew whole into the committed report.

usage: scripts/paper_study_report_merge.py COMMITTED_REPORT RUN_REPORT NAME.png ...

Where the study's drops ran on several machines, no one machine holds every drop's series, so
`grainfall report` on any of them lacks the drops of the others, and scripts/paper_study_publish.sh
keeps the committed report.html. This takes from RUN_REPORT (`grainfall report` of this machine's
run folder, the same generator) the figures named (the PNGs that publishing just copied into
docs/paper-study/figures/, which lack no drop that the committed ones have) and puts each into
COMMITTED_REPORT in place of the figure with the same id, or, where the committed report has
none, after the figure that precedes it in RUN_REPORT, with its line in the contents. The rest
of the committed report stays byte for byte. Prints what it did; writes atomically.
"""
import os
import re
import sys

FIG = re.compile(r'^<figure id="([^"]+)">')
NAV = re.compile(r'^<li><a href="#(fig-[^"]+)">')


def anchor(png):
    """The id `grainfall report` gives a figure: its file stem, non-alphanumerics as '-'."""
    stem = os.path.basename(png)[: -len(".png")] if png.endswith(".png") else os.path.basename(png)
    return "fig-" + re.sub(r"[^A-Za-z0-9]", "-", stem)


# The single-drop figures of one material and height, in the order `grainfall report` draws them.
KINDS = ["energy-potential", "energy-kinetic", "energy-total", "coordination", "dispersion"]
SINGLE = re.compile(r"^fig-(" + "|".join(KINDS) + r")-(.+)-h(\d+)$")


def place(fid, figs, order):
    """The committed figure that `fid` goes after: for a single-drop figure, the last one of its
    material at a lower height, or at its height of a kind drawn before it (the report draws
    them by height, then kind); for another, the nearest figure before it in the run's order
    that the committed report has."""
    m = SINGLE.match(fid)
    if m:
        key = (int(m.group(3)), KINDS.index(m.group(1)))
        before = [
            f
            for f in figs
            if (n := SINGLE.match(f)) and n.group(2) == m.group(2)
            and (int(n.group(3)), KINDS.index(n.group(1))) < key
        ]
        if before:
            return max(before, key=figs.get)
    before = [f for f in order[: order.index(fid)] if f in figs]
    if not before:
        raise SystemExit(f"{fid}: no figure before it in the committed report to place it after")
    return before[-1]


def lines_by_id(lines, pattern):
    return {m.group(1): i for i, l in enumerate(lines) if (m := pattern.match(l))}


def merge(committed, run, names):
    out = list(committed)
    run_figs, run_nav = lines_by_id(run, FIG), lines_by_id(run, NAV)
    order = sorted(run_figs, key=run_figs.get)
    replaced, added = [], []
    for fid in (anchor(n) for n in names):
        if fid not in run_figs:
            continue
        figs, nav = lines_by_id(out, FIG), lines_by_id(out, NAV)
        if fid in figs:
            if out[figs[fid]] != run[run_figs[fid]]:
                out[figs[fid]] = run[run_figs[fid]]
                replaced.append(fid)
            continue
        prev = place(fid, figs, order)
        out.insert(figs[prev] + 1, run[run_figs[fid]])
        if fid in run_nav and prev in nav:
            out.insert(nav[prev] + 1, run[run_nav[fid]])
        added.append(fid)
    return out, replaced, added


def main():
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    committed_path, run_path, names = sys.argv[1], sys.argv[2], sys.argv[3:]
    with open(committed_path, encoding="utf-8") as f:
        committed = f.read().split("\n")
    with open(run_path, encoding="utf-8") as f:
        run = f.read().split("\n")
    out, replaced, added = merge(committed, run, names)
    if not replaced and not added:
        print(f"{committed_path}: no figure to put in")
        return
    tmp = committed_path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write("\n".join(out))
    os.replace(tmp, committed_path)
    n = sum(1 for l in out if FIG.match(l))
    print(
        f"{committed_path}: {len(added)} figure(s) added ({', '.join(added) or 'none'}), "
        f"{len(replaced)} redrawn; {n} figures"
    )


if __name__ == "__main__":
    main()
