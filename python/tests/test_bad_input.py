"""Bad input raises ValueError with grainfall's message (naming the field and its range)."""

import numpy as np
import pytest

import grainfall as gf


def test_bad_impact_options():
    with pytest.raises(ValueError, match=r"speed = -1 is out of range"):
        gf.impact(speed=-1.0)
    with pytest.raises(ValueError, match=r"damping = foo"):
        gf.impact(damping="foo")
    with pytest.raises(ValueError, match=r"target = wallz"):
        gf.impact(target="wallz")
    with pytest.raises(ValueError, match=r"material = lead is unknown"):
        gf.impact(material="lead")
    with pytest.raises(ValueError, match=r"give one of them"):
        gf.impact(beta=0.1, restitution=0.5)
    with pytest.raises(TypeError):
        gf.impact(no_such_option=1)


def test_bad_material_and_simulation_input():
    with pytest.raises(ValueError, match=r"poisson"):
        gf.Material(1e9, 0.7, 2700.0, 0.3)
    sim = gf.Simulation()
    with pytest.raises(ValueError, match=r"radius"):
        sim.add_sphere([0, 0, 0], -0.001)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        sim.add_spheres(np.zeros((4, 2)), 0.001)
    with pytest.raises(ValueError, match=r"2 values for 3 positions"):
        sim.add_spheres(np.zeros((3, 3)), [0.001, 0.001])
    with pytest.raises(ValueError, match=r"finite"):
        sim.add_sphere([0, float("nan"), 0], 0.001)
    with pytest.raises(ValueError, match=r"dt_fraction"):
        sim.add_sphere([0, 0, 0], 0.004)
        sim.set_dt_fraction(2.0)
    with pytest.raises(ValueError, match=r"wall = roof is unknown"):
        sim.wall("roof")
    with pytest.raises(ValueError, match=r"sphere id = 7"):
        sim.set_velocity(7, [0, 0, 0])
    with pytest.raises(ValueError, match=r"contact = linear"):
        gf.Simulation(contact="linear")


def test_bad_files(tmp_path):
    with pytest.raises(ValueError, match=r"cannot read"):
        gf.Sample.load(str(tmp_path / "missing.sample"))
    bad = tmp_path / "bad.sample"
    bad.write_bytes(b"not a sample at all")
    with pytest.raises(ValueError, match=r"bad.sample"):
        gf.Sample.load(str(bad))
    toml = tmp_path / "bad.toml"
    toml.write_text("[particles]\ncount = -3\n")
    with pytest.raises(ValueError, match=r"count"):
        gf.prepare(str(toml))


def test_bad_packing_files(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("id,x,y,z,radius\n0,0.01,0.01,zz,0.004\n")
    with pytest.raises(ValueError, match=r"bad.csv: line 2: column 4 \(z\): 'zz'"):
        gf.Sample.import_packing(str(bad), "csv")
    with pytest.raises(ValueError, match=r"format = xyz"):
        gf.Sample.import_packing(str(bad), "xyz")
