"""A protocol the command line does not have, written in Python: slow uniaxial compression.

A loose random gas of aluminium spheres (the paper's material, radii 3.6-4 mm, solid fraction
0.2) in a box with frictional walls; the top wall moves down at a constant slow speed and we
print the vertical stress on it against the axial strain, with the coordination number and
the unbalanced force ratio: the stress stays near zero until the packing jams (solid fraction
about 0.6) and then rises steeply. Gravity is off, so the stress is the compression's alone.

    python examples/custom_protocol.py            # a few seconds
    python examples/custom_protocol.py --strain 0.7 --speed 0.01
"""

import argparse

import numpy as np

import grainfall as gf


def build(n, width, r, fraction, seed):
    """n spheres of radii 0.9-1.0 r placed at random without overlap (random sequential
    addition) in a width x width box tall enough for the solid fraction `fraction`."""
    rng = np.random.default_rng(seed)
    radii = r * rng.uniform(0.9, 1.0, n)
    height = np.sum(4.0 / 3.0 * np.pi * radii**3) / (fraction * width * width)
    pos = np.empty((n, 3))
    for k in range(n):
        for _ in range(100000):
            lo, rk = radii[k], radii[k]
            p = rng.uniform([lo, lo, lo], [width - rk, width - rk, height - rk])
            d = np.linalg.norm(pos[:k] - p, axis=1)
            if np.all(d > radii[:k] + rk):
                pos[k] = p
                break
        else:
            raise RuntimeError("could not place the spheres: lower the solid fraction")
    # A contact dashpot (tsuji) rather than the paper's mass-proportional damping: the latter
    # drags every moving sphere, so the wall would push a viscous fluid; the dashpot only makes
    # collisions inelastic, so the loose gas carries almost no stress until it jams.
    sim = gf.Simulation(damping="tsuji", beta=0.3, gravity=[0.0, 0.0, 0.0])
    sim.add_material(gf.Material.paper_aluminium())
    sim.add_spheres(pos, radii)
    sim.add_box([0.0, 0.0, 0.0], [width, width, height])
    sim.set_dt_fraction(0.2)
    return sim, height


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strain", type=float, default=0.68, help="final axial strain")
    ap.add_argument("--speed", type=float, default=0.02, help="top wall speed, m/s")
    ap.add_argument("--rows", type=int, default=17, help="table rows")
    args = ap.parse_args()

    r = 0.004
    width = 0.04
    sim, h0 = build(150, width, r, fraction=0.2, seed=1)
    sim.set_wall_velocity("top", [0.0, 0.0, -args.speed])
    area = sim.wall("top")["area"]
    solid = np.sum(4.0 / 3.0 * np.pi * sim.radii() ** 3)
    print(f"{len(sim)} spheres, box {width * 1e3:.0f} x {width * 1e3:.0f} x "
          f"{h0 * 1e3:.1f} mm, top wall at {args.speed} m/s, dt = {sim.dt:.3e} s")
    print(f"{'strain':>8} {'fraction':>9} {'stress_kPa':>11} {'Z':>6} {'ratio':>8} {'KE_J':>10}")
    travel = args.strain * h0
    for k in range(1, args.rows + 1):
        sim.run(travel / args.speed / args.rows)
        top = sim.wall("top")
        h = top["point"][2]
        strain = (h0 - h) / h0
        # The force the spheres exert on the top wall along its inward normal, over its
        # area: compression is positive.
        stress = top["normal_stress_pa"]
        e = sim.energy()
        print(f"{strain:8.4f} {solid / (area * h):9.4f} {stress / 1e3:11.4f} "
              f"{sim.coordination()['particles']:6.2f} {sim.unbalanced_force_ratio():8.2e} "
              f"{e['kinetic']:10.3e}")


if __name__ == "__main__":
    main()
