"""A small drop end to end: prepare, save and load the sample, drop it (about 7 s)."""

import math
from pathlib import Path

import numpy as np

import grainfall as gf

TINY = Path(__file__).parent / "data" / "tiny.toml"


def test_prepare_save_load_drop(tmp_path):
    sample = gf.prepare(str(TINY))
    assert len(sample) == 70
    path = tmp_path / "tiny.sample"
    sample.save(str(path))
    again = gf.Sample.load(str(path))
    np.testing.assert_array_equal(again.simulation.positions(), sample.simulation.positions())
    assert again.scenario["name"] == "pytiny"

    # out as CSV and back in: the same spheres, to the bit
    sample.export(str(tmp_path / "tiny.csv"), "csv")
    imported = gf.Sample.import_packing(
        str(tmp_path / "tiny.csv"), "csv", container_mm=(40.0, 40.0, 40.0), scenario=str(TINY)
    )
    np.testing.assert_array_equal(imported.simulation.positions(), sample.simulation.positions())
    np.testing.assert_array_equal(imported.simulation.radii(), sample.simulation.radii())

    r, final = gf.drop_with_state(again, h0_mm=20.0)
    assert r.particles == 70 and len(final) == 70
    assert r.h0_mm == 20.0 and r.reached_target
    # the lowest sphere falls h0 freely before it touches the floor: t = sqrt(2 h0 / g) in
    # real-equivalent time; detection is within a step (dt ~ 3e-5 s simulated, ~1e-6 s real),
    # and the sample settles a little under its own weight while lifted, so allow 1%.
    t_free = math.sqrt(2 * 0.020 / 9.81)
    assert abs(r.first_floor_contact_real_s / t_free - 1.0) < 0.01
    # h_f lies between the lowest and highest top of a sphere of the surface
    tops = final.positions()[:, 2] + final.radii()
    assert 0.0 < r.h_f_mm * 1e-3 <= tops.max()
    assert r.to_dict()["h_f_mm"] == r.h_f_mm
