"""Packing-file ids and types: an imported file's ids and materials come through the sample's
arrays, its export and a drop; placed spheres are numbered 1..N (a second or two)."""

import numpy as np
import pytest

import grainfall as gf

SCENARIO = """
name = "typed"

[[materials]]
name = "glass"
youngs_modulus_pa = 6.3e10
poisson = 0.22
density_kg_m3 = 2.5e6
friction = 0.35

[[materials]]
name = "steel"
preset = "steel"

[container]
wall = "steel"

[physics]
beta = 0.02

[drop]
ratio_target = 0.05
kinetic_fraction = 0.01
max_real_time_s = 1.0

[output]
vtk_every_real_s = 0.0
plots = false
"""


def typed_files(tmp_path):
    csv = tmp_path / "typed.csv"
    rows = ["id,type,x,y,z,radius"]
    # ids 7, 3, 12 of types 1, 2, 1, one above the other, not in id order
    for i, t, z in [(7, 1, 0.030), (3, 2, 0.004), (12, 1, 0.017)]:
        rows.append(f"{i},{t},0.015,0.015,{z!r},0.004")
    csv.write_text("\n".join(rows) + "\n")
    scenario = tmp_path / "typed.toml"
    scenario.write_text(SCENARIO)
    return str(csv), str(scenario)


def test_imported_ids_and_types_come_through(tmp_path):
    csv, scenario = typed_files(tmp_path)
    sample = gf.Sample.import_packing(
        csv, "csv", material="1=glass,2=steel", scenario=scenario, container_mm=(30.0, 30.0, 40.0)
    )
    # rows in the order of the file's ids
    assert sample.ids.dtype == np.int64
    assert list(sample.ids) == [3, 7, 12]
    sim = sample.simulation
    assert list(sim.file_ids()) == [3, 7, 12]
    assert list(sim.ids()) == [0, 1, 2]
    assert list(sim.material_indices()) == [1.0, 0.0, 0.0]  # steel, glass, glass
    np.testing.assert_array_equal(sim.positions()[:, 2], [0.004, 0.030, 0.017])

    out = tmp_path / "out.csv"
    sample.export(str(out), "csv")
    lines = out.read_text().splitlines()
    assert lines[0] == "id,x,y,z,radius,material,type,vx,vy,vz"
    assert [tuple(l.split(",")[i] for i in (0, 5, 6)) for l in lines[1:]] == [
        ("3", "steel", "2"),
        ("7", "glass", "1"),
        ("12", "glass", "1"),
    ]

    r, final = gf.drop_with_state(sample, h0_mm=5.0)
    assert r.material == "glass+steel"
    assert list(final.file_ids()) == [3, 7, 12]


def test_bad_maps_raise_and_placed_spheres_count_from_one(tmp_path):
    csv, scenario = typed_files(tmp_path)
    with pytest.raises(ValueError, match=r"line 3: column 2 \(type\): type 2 has no material"):
        gf.Sample.import_packing(csv, "csv", material="1=glass", scenario=scenario)
    with pytest.raises(ValueError, match="unknown material 'stone'"):
        gf.Sample.import_packing(csv, "csv", material="1=glass,2=stone", scenario=scenario)

    sim = gf.Simulation(damping="none")
    al = sim.add_material(gf.Material.paper_aluminium())
    sim.add_spheres(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]), np.full(2, 0.004), material=al)
    assert list(sim.file_ids()) == [1, 2]
