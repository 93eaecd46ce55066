"""The paper's Fig. 8 from Python: the coefficient of restitution against beta.

Aluminium and steel spheres (radius 4 mm, the paper's mass-scaled densities) hitting a plate
and an identical sphere at 0.1 m/s with the paper's mass-proportional damping. Writes
restitution_vs_beta.png with matplotlib when it is installed; prints the table in any case.

    python examples/restitution_vs_beta.py [--out restitution_vs_beta.png]
"""

import argparse

import grainfall as gf

BETAS = [0.0005, 0.001, 0.002, 0.003, 0.005, 0.01, 0.02, 0.05, 0.1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="restitution_vs_beta.png")
    ap.add_argument("--speed", type=float, default=0.1, help="impact speed, m/s")
    ap.add_argument("--damping", default="paper")
    args = ap.parse_args()

    rows = gf.restitution(material="all", target="all", betas=BETAS, speed=args.speed,
                          damping=args.damping)
    print(f"{'material':<10} {'target':<7} {'beta':>7} {'e':>9} {'e_struck':>9} {'t_c_s':>10}")
    for r in rows:
        print(f"{r.material:<10} {r.target.lower():<7} {r.beta:7.4f} {r.restitution:9.5f} "
              f"{r.restitution_struck:9.5f} {r.contact_time_s:10.3e}")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: table only")
        return
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for mat in ("aluminium", "steel"):
        for tgt, marker in (("Plate", "o"), ("Sphere", "s")):
            pts = [(r.beta, r.restitution) for r in rows
                   if r.material == mat and r.target == tgt]
            ax.plot(*zip(*pts), marker=marker, label=f"{mat} on {tgt.lower()}")
    ax.set_xscale("log")
    ax.set_xlabel("damping ratio beta")
    ax.set_ylabel("coefficient of restitution e")
    ax.set_title(f"Restitution against beta ({args.damping} damping, {args.speed} m/s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=150)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
