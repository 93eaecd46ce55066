"""A Hertz impact from Python against the closed-form theory, and damping's effect."""

import math

import grainfall as gf


def hertz_theory(material, radius, speed):
    """Undamped Hertz impact of a sphere on a half-space of its own material.

    E* = G / (1 - nu) (two like bodies: 1/E* = 2 (1 - nu^2) / E), R* = R, m* = m;
    delta_max = (15 m v^2 / (16 E* sqrt(R)))^(2/5), F_max = 4/3 E* sqrt(R) delta_max^(3/2),
    t_c = 2 (delta_max / v) * integral_0^1 dx / sqrt(1 - x^(5/2)), the integral being
    (2/5) B(2/5, 1/2) = 1.4716...
    """
    e_star = material.shear_modulus_pa / (1.0 - material.poisson)
    m = material.density * 4.0 / 3.0 * math.pi * radius**3
    delta = (15.0 * m * speed**2 / (16.0 * e_star * math.sqrt(radius))) ** 0.4
    f_max = 4.0 / 3.0 * e_star * math.sqrt(radius) * delta**1.5
    integral = 0.4 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)
    return delta, f_max, 2.0 * delta / speed * integral


def test_undamped_hertz_impact_matches_theory():
    steel = gf.Material.paper_steel()
    r = gf.impact(material=steel, target="plate", speed=0.1, beta=0.0, damping="none")
    delta, f_max, t_c = hertz_theory(steel, 0.004, 0.1)
    # dt is t_c / 500: velocity Verlet's energy error over a contact is of order
    # (dt / t_c)^2 = 4e-6, the peak sampled within a step is off by at most that order too,
    # and the contact's start and end are interpolated within a step. 1e-4 leaves a margin of
    # 25 over that and is far below any physical effect (a beta of 1e-4 changes e by ~1e-4).
    assert abs(r.restitution - 1.0) < 1e-4
    assert abs(r.max_overlap_m / delta - 1.0) < 1e-4
    assert abs(r.max_force_n / f_max - 1.0) < 1e-4
    assert abs(r.contact_time_s / t_c - 1.0) < 1e-4
    # the result's own theory is the same closed form
    assert abs(r.hertz.contact_time_s / t_c - 1.0) < 1e-9
    d = r.to_dict()
    assert d["restitution"] == r.restitution and d["hertz"]["max_force_n"] == r.hertz.max_force_n
    assert r.restitution_requested is None


def test_damping_lowers_restitution_monotonically():
    rows = gf.restitution(material="aluminium", target="plate", betas=[0.0, 0.01, 0.05])
    es = [row.restitution for row in rows]
    assert [row.beta for row in rows] == [0.0, 0.01, 0.05]
    assert abs(es[0] - 1.0) < 1e-4
    assert es[0] > es[1] > es[2] > 0.0


def test_restitution_option_finds_its_beta():
    r = gf.impact(material="aluminium", restitution=0.8, damping="tsuji")
    # beta_for_restitution bisects to 1e-5 in e
    assert abs(r.restitution - 0.8) < 2e-5
    assert r.restitution_requested == 0.8
    assert r.beta > 0.0
