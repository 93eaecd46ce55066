"""gf.calibrate: the posterior of a sweep folder with a friction per beta, as numpy arrays,
checked on made-up drops from a known smooth model; bad input raises ValueError."""

import math

import numpy as np
import pytest

import grainfall as gf


def model(beta, mu, h0):
    x = math.log(beta / 0.002)
    return 40.0 + (1.2 - h0 / 500.0) * x - (2.0 + h0 / 100.0) * (mu - 0.3)


HEADER = ("test,material,beta,h0_mm,h_f_mm,h_f_surface_mm,packing_fraction,max_kinetic_j,"
          "potential_at_first_contact_j,kinetic_at_first_contact_j,steps,wall_clock_s\n")


def make_folder(tmp_path):
    # Sixteen design points on a 4 x 4 grid of (log beta, friction), two heights, exact values.
    betas, mus = [], []
    for b in (0.001, 0.002, 0.004, 0.008):
        for m in (0.15, 0.25, 0.35, 0.45):
            betas.append(b)
            mus.append(m)
    heights = (100.0, 600.0)
    (tmp_path / "sweep.toml").write_text(
        'name = "c"\nprefix = "T"\nbetas = [%s]\nfrictions = [%s]\nh0_mm = [100.0, 600.0]\n'
        '[[samples]]\nname = "C"\nscenario = "paper:SA"\n'
        % (", ".join(repr(b) for b in betas), ", ".join(repr(m) for m in mus))
    )
    lines = [HEADER]
    for k, (b, m) in enumerate(zip(betas, mus)):
        for j, h in enumerate(heights):
            lines.append("TC%d%s,aluminium,%r,%r,%r,,0.6,1,1,1,10,1\n"
                         % (k + 1, "ab"[j], b, h, model(b, m, h)))
    (tmp_path / "results.csv").write_text("".join(lines))
    meas = tmp_path / "m.csv"
    meas.write_text("material,h0_mm,h_f_mm,sd_mm\naluminium,100,%r,0.2\naluminium,600,%r,0.2\n"
                    % (model(0.003, 0.3, 100.0), model(0.003, 0.3, 600.0)))
    return meas


def test_the_posterior_comes_back_as_arrays_around_the_truth(tmp_path):
    meas = make_folder(tmp_path)
    p = gf.calibrate(tmp_path, meas, {"friction": (0.1, 0.5), "beta": (0.0005, 0.01, "log")})
    assert p["names"] == ["beta", "friction"]
    assert p["mean"].shape == (2,) and p["ci68"].shape == (2, 2) and p["ci95"].shape == (2, 2)
    assert p["correlation"].shape == (2, 2)
    assert p["samples"].shape == (16, 2) and p["weights"].shape == (16,)
    assert abs(p["weights"].sum() - 1.0) < 1e-9
    assert p["drops"] == 32
    for k, truth in enumerate((0.003, 0.3)):
        lo, hi = p["ci95"][k]
        assert lo < truth < hi, (k, p["ci95"])
    assert np.allclose(np.diag(p["correlation"]), 1.0)


def test_bad_priors_and_a_box_outside_every_point_raise_valueerror(tmp_path):
    meas = make_folder(tmp_path)
    with pytest.raises(ValueError, match="unknown parameter 'stiffness'"):
        gf.calibrate(tmp_path, meas, {"stiffness": (0.0, 1.0)})
    with pytest.raises(ValueError, match="excludes every simulated point"):
        gf.calibrate(tmp_path, meas, {"beta": "log:0.02:0.05", "friction": "0.1:0.5"})
    with pytest.raises(ValueError, match="allowed"):
        gf.calibrate(tmp_path, meas, {"friction": (0.1,)})
