#!/usr/bin/env python3
"""Rewrites the generated parts of docs/paper-study/README.md from the committed drops.

usage: scripts/paper_study_page.py [--check]

Two blocks of the page are made from docs/paper-study/run/cases/*/summary.json, so that they
cannot drift from the drops: the table of finished drops (between the markers
`<!-- finished-drops:begin -->` and `<!-- finished-drops:end -->`) and the conclusions table
of scripts/paper_study_conclusions.py (between `<!-- conclusions:begin -->` and
`<!-- conclusions:end -->`), and the table of h_f against beta and h0 per sample, means over
the finished packings with their SD (between `<!-- hf-table:begin -->` and
`<!-- hf-table:end -->`), and the time the drops and preparations took by their summaries
(between `<!-- study-time:begin -->` and `<!-- study-time:end -->`). It also redraws the page's figures of the tables
(Figs. 10, 12, 13, 18 and 19, into docs/paper-study/figures/: `grainfall collect` and
`grainfall figures` on a copy of run/, which needs only the summaries) with
the binary named by $GRAINFALL, else target/release/grainfall where it exists. Run it after
scripts/paper_study_sync.sh. With --check it changes nothing and exits 1 where the tables are
not what it would write.
"""

import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGE = os.path.join(ROOT, "docs", "paper-study", "README.md")
CASES = os.path.join(ROOT, "docs", "paper-study", "run", "cases")


def test_key(name):
    """Sample, beta number, height letter, replicate: TA1a, TA1b, ..., TA1a.r2 after the rest."""
    m = re.fullmatch(r"T([AS])(\d)([a-h])(?:\.r(\d+))?", name)
    if not m:
        return (9, name)
    sample, beta, height, rep = m.groups()
    return (int(rep or 1), sample, int(beta), height)


def drops_table():
    rows = []
    for c in sorted(os.listdir(CASES), key=test_key):
        p = os.path.join(CASES, c, "summary.json")
        if not os.path.isfile(p):
            continue
        with open(p) as f:
            d = json.load(f)
        rows.append(
            "| %s | %s | %d | %.2f (%.2f) | %.4f | %.3f | %d | `%s` |"
            % (
                c,
                d["beta"],
                d["h0_mm"],
                d["h_f_mm"],
                d["h_f_surface_mm"],
                d["packing_fraction"],
                d["max_kinetic_j"],
                d["steps"],
                d["state_hash"],
            )
        )
    head = [
        "| test | β | h0 (mm) | h_f (surface rule) mm | packing | peak KE (J) | steps | state |",
        "|---|---|---|---|---|---|---|---|",
    ]
    return "\n".join(head + rows), len(rows)


sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import paper_study_conclusions as conc  # noqa: E402  (the names and grid of the study's cases)


def hf_table():
    """h_f (mm) per beta and h0 for each sample: one drop's value, or the mean of the
    packings finished with the SD between them and their count."""
    runs = conc.load(CASES)
    order = sorted(conc.HEIGHTS.values())
    out = []
    for smp, label in conc.SAMPLES.items():
        out.append(f"**{label}**, h_f in mm:\n")
        out.append("| β | " + " | ".join(f"{h} mm" for h in order) + " |")
        out.append("|---|" + "---|" * len(order))
        for beta in conc.BETAS:
            cells = []
            for h in order:
                v = [s["h_f_mm"] for s in runs.get((smp, beta, h), [])]
                if not v:
                    cells.append("–")
                elif len(v) == 1:
                    cells.append(f"{v[0]:.2f}")
                else:
                    cells.append(f"{statistics.fmean(v):.2f} ± {statistics.stdev(v):.2f} ({len(v)})")
            out.append(f"| {beta} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out).rstrip("\n")


def study_time():
    """What the finished drops and the preparations of their samples took, by their
    summaries' wall clocks (each preparation once: every drop of a sample embeds it)."""
    drops, steps, preps = [], 0, {}
    for c in os.listdir(CASES):
        p = os.path.join(CASES, c, "summary.json")
        if not os.path.isfile(p):
            continue
        with open(p) as f:
            d = json.load(f)
        drops.append(d["wall_clock_s"])
        steps += d["steps"] * d["particles"]
        prep = d["preparation"]
        key = (d["material"], d.get("seed"))
        preps[key] = (prep["wall_clock_s"], sum(ph["steps"] for ph in prep["phases"]))
    if not drops:
        return "No drop has finished yet."
    h = sum(drops) / 3600
    ph = sum(w for w, _ in preps.values()) / 3600
    return (
        f"{len(drops)} drops: {h:.1f} hours of drop time by their summaries' wall clocks "
        f"({min(drops) / 60:.1f} to {max(drops) / 60:.1f} minutes each; {steps:.3g} "
        f"particle-steps), and {len(preps)} preparations: {ph:.1f} hours "
        f"({min(n for _, n in preps.values()):,} to {max(n for _, n in preps.values()):,} steps "
        f"each). Run two at a time (one thread each) on the project's 2-core AMD EPYC VMs (a "
        f"Zen 3 until the night of 23 December, a Zen 1 since), often beside other work on the "
        f"same cores, so these are the study's cost under its real conditions, "
        f"about {(h + ph) / 2:.1f} hours of the machine, not its speed on an idle one "
        f"([../performance.md](../performance.md#full-size-drops) has that)."
    )


def conclusions():
    out = subprocess.run(
        [sys.executable, os.path.join(ROOT, "scripts", "paper_study_conclusions.py"), CASES],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return out.rstrip("\n").replace(CASES, "docs/paper-study/run/cases")


def redraw_figures():
    """The figures of the tables from a copy of run/, into figures/; False without a binary."""
    gf = os.environ.get("GRAINFALL") or os.path.join(ROOT, "target", "release", "grainfall")
    if not os.path.isfile(gf):
        return False
    with tempfile.TemporaryDirectory() as tmp:
        run = os.path.join(tmp, "run")
        shutil.copytree(os.path.join(ROOT, "docs", "paper-study", "run"), run)
        for args in (["collect", run], ["figures", run, "--out", os.path.join(tmp, "fig")]):
            subprocess.run([gf] + args, check=True, capture_output=True)
        out = os.path.join(ROOT, "docs", "paper-study", "figures")
        os.makedirs(out, exist_ok=True)
        for material in ("aluminium", "steel"):
            for stem in (
                f"hf_vs_h0_{material}",
                f"hf_vs_beta_{material}",
                f"potential_at_first_contact_{material}",
                f"kinetic_at_first_contact_{material}",
            ):
                for ext in ("png", "svg"):
                    src = os.path.join(tmp, "fig", f"{stem}.{ext}")
                    # A material with no finished drop yet has no figure.
                    if os.path.isfile(src):
                        shutil.copy(src, out)
    return True


def replace_block(text, name, body):
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    a, b = text.find(begin), text.find(end)
    if a < 0 or b < a:
        sys.exit(f"{PAGE}: the markers {begin} and {end} are missing")
    return text[: a + len(begin)] + "\n" + body + "\n" + text[b:]


def main():
    check = "--check" in sys.argv[1:]
    with open(PAGE) as f:
        old = f.read()
    table, n = drops_table()
    new = replace_block(old, "finished-drops", table)
    new = replace_block(new, "conclusions", conclusions())
    new = replace_block(new, "hf-table", hf_table())
    new = replace_block(new, "study-time", study_time())
    if check:
        if new != old:
            print(f"{PAGE} is not up to date: run scripts/paper_study_page.py", file=sys.stderr)
            sys.exit(1)
        return
    with open(PAGE, "w") as f:
        f.write(new)
    drawn = redraw_figures()
    print(f"{PAGE}: {n} finished drops" + ("; figures redrawn" if drawn else "; no binary: figures left"))


if __name__ == "__main__":
    main()
