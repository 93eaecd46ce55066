"""The contact sub-models beyond the paper's law, through the Python keywords."""

import pytest

import grainfall as gf


def test_tangential_dashpot_and_rolling_show_in_the_impact_ledger():
    paper = gf.impact(angle_deg=30.0, damping="tsuji", restitution=0.5)
    assert paper.dissipation["tangential_damping_j"] == 0.0
    assert paper.dissipation["rolling_j"] == 0.0
    r = gf.impact(
        angle_deg=30.0,
        damping="tsuji",
        restitution=0.5,
        tangential="mindlin_rescale/force",
        tangential_damping="tsuji",
        rolling="constant-torque",
        rolling_friction=0.1,
    )
    assert r.dissipation["tangential_damping_j"] > 0.0
    assert r.dissipation["rolling_j"] > 0.0
    # The tangential dashpot and the rolling torque take spin and tangential speed away.
    assert abs(r.rebound_spin_rad_s) < abs(paper.rebound_spin_rad_s)


def test_material_takes_a_rolling_friction():
    m = gf.Material(26e9, 0.34, 2.7e6, 0.18, name="al", rolling_friction=0.05)
    assert m.rolling_friction == 0.05
    with pytest.raises(ValueError, match="rolling_friction"):
        gf.Material(26e9, 0.34, 2.7e6, 0.18, rolling_friction=-1.0)


def test_bad_contact_options_raise_value_errors_naming_the_keyword():
    with pytest.raises(ValueError, match="tangential"):
        gf.impact(tangential="bogus")
    with pytest.raises(ValueError, match="rolling"):
        gf.impact(rolling="sticky")
    # LAMMPS' x_gammat scales the normal contact dashpot: the paper's damping has none.
    with pytest.raises(ValueError, match="x_gammat"):
        gf.Simulation(damping="paper", tangential_damping="x_gammat")
    sim = gf.Simulation(damping="tsuji", beta=0.1, tangential_damping="x_gammat", x_gammat=0.5,
                        rolling="constant-torque")
    assert sim is not None
    with pytest.raises(ValueError, match="k_roll"):
        gf.impact(rolling="sds")
    r = gf.impact(angle_deg=20.0, damping="tsuji", beta=0.1, rolling="sds", k_roll=1e4,
                  gamma_roll=0.01, rolling_friction=0.1)
    assert r.dissipation["rolling_j"] >= 0.0
