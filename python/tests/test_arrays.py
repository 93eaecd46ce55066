"""Arrays' shapes, dtypes, units and copy semantics, on cases with exact answers."""

import math

import numpy as np
import pytest

import grainfall as gf


def free_spheres(n=5):
    sim = gf.Simulation(damping="none", gravity=[0.0, 0.0, -9.81])
    al = sim.add_material(gf.Material.paper_aluminium())
    pos = np.column_stack([np.arange(n) * 0.02, np.zeros(n), np.full(n, 1.0)])
    radii = np.linspace(0.003, 0.004, n)
    ids = sim.add_spheres(pos, radii, material=al)
    return sim, pos, radii, ids


def test_shapes_dtypes_and_ids():
    sim, pos, radii, ids = free_spheres()
    assert list(ids) == [0, 1, 2, 3, 4]
    assert len(sim) == 5
    sim.set_dt_fraction(0.2)  # forces need a time step (they include the velocity terms)
    for a in (sim.positions(), sim.velocities(), sim.spins(), sim.forces(), sim.torques()):
        assert a.shape == (5, 3) and a.dtype == np.float64
    assert sim.radii().shape == (5,) and sim.ids().shape == (5,)
    np.testing.assert_array_equal(sim.positions(), pos)
    np.testing.assert_array_equal(sim.radii(), radii)
    rho = gf.Material.paper_aluminium().density
    np.testing.assert_allclose(sim.masses(), rho * 4.0 / 3.0 * math.pi * radii**3, rtol=1e-14)


def test_free_fall_in_si_units():
    sim, pos, _, _ = free_spheres()
    dt = sim.set_dt_fraction(0.2)
    n = sim.run(0.01)
    t = n * dt
    assert abs(sim.time - t) < 1e-15
    # velocity Verlet is exact for a constant acceleration (to rounding over n steps)
    z = sim.positions()[:, 2]
    np.testing.assert_allclose(z, 1.0 - 0.5 * 9.81 * t * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.velocities()[:, 2], -9.81 * t, rtol=1e-9)
    np.testing.assert_allclose(sim.forces()[:, 2], -9.81 * sim.masses(), rtol=1e-12)


def test_arrays_are_copies():
    sim, pos, _, _ = free_spheres()
    p = sim.positions()
    p[:] = 0.0
    np.testing.assert_array_equal(sim.positions(), pos)


def test_contacts_and_coordination_of_a_pressed_pair():
    # Two like spheres overlapping by delta, no gravity, no damping: the force is Hertz's
    # 4/3 E* sqrt(R*) delta^(3/2) with E* = G / (1 - nu) (two like bodies), R* = R / 2, along
    # the line of centres.
    m = gf.Material.paper_aluminium()
    sim = gf.Simulation(damping="none", gravity=[0.0, 0.0, 0.0])
    sim.add_material(m)
    r, delta = 0.004, 1e-6
    sim.add_sphere([0.0, 0.0, 0.0], r)
    sim.add_sphere([2 * r - delta, 0.0, 0.0], r)
    sim.set_dt_fraction(0.2)
    c = sim.contacts()
    assert list(c["i"]) == [0] and list(c["j"]) == [1]
    assert c["force"].shape == (1, 3)
    assert abs(c["overlap"][0] / delta - 1.0) < 1e-9
    e_star = m.shear_modulus_pa / (1.0 - m.poisson)
    f = 4.0 / 3.0 * e_star * math.sqrt(r / 2) * delta**1.5
    # the force on sphere 0 pushes it away from sphere 1 (along -x)
    assert abs(-c["force"][0, 0] / f - 1.0) < 1e-6
    assert sim.coordination()["particles"] == 1.0
    e = sim.energy()
    assert abs(e["elastic"] / (0.4 * f * delta) - 1.0) < 1e-6  # Hertz: 2/5 F delta


def test_walls_and_velocities():
    sim = gf.Simulation()
    sim.add_sphere([0.0, 0.0, 0.01], 0.004)
    sim.add_wall("floor", [0, 0, 0], [0, 0, 1], area=1e-4)
    sim.set_velocities(np.array([[0.0, 0.0, -0.1]]))
    assert sim.velocities()[0, 2] == -0.1
    assert sim.wall_names == ["floor"]
    w = sim.wall("floor")
    assert w["normal"] == [0.0, 0.0, 1.0] and w["area"] == 1e-4


def test_ctrl_c_interrupts_a_long_step():
    import _thread
    import signal
    import threading
    import time

    # A process started in the background by a non-interactive shell inherits SIGINT as
    # ignored, and Python then installs no handler: interrupt_main would do nothing and the
    # step would run for hours. Python's own handler is what a terminal user has.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    sim = gf.Simulation()
    sim.add_sphere([0.0, 0.0, 1.0], 0.004)
    sim.set_dt_fraction(0.2)
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    t0 = time.time()
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.step(10**12)  # hours of work without the interrupt
    finally:
        signal.signal(signal.SIGINT, previous)
    assert time.time() - t0 < 10.0
    assert 0 < sim.steps < 10**12
