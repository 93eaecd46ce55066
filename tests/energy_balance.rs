//! Energy balance over a pour of a few hundred spheres into a box, with friction and damping:
//! kinetic + rotational + potential + elastic + dissipated (damping + friction) - wall work stays
//! within 0.5% of its initial value, while dissipation takes a large share of the energy (so the
//! balance is tested, not trivially met). The simplified Mindlin spring, whose stiffness follows
//! the contact radius, is not conservative: the energy it gains or loses that way is a source
//! term of its own in the ledger (`stiffening`), printed here.

use crate::common;
use grainfall::contact::{ContactModel, DampingModel};
use grainfall::observe::energy;
use grainfall::protocol::pile::LatticeFill;
use grainfall::{Material, Simulation, Vec3};

fn pour(damping: DampingModel) -> (f64, f64, f64) {
    let (dissipated, worst, friction, _) = pour_with(ContactModel {
        damping,
        ..Default::default()
    });
    (dissipated, worst, friction)
}

/// The pour with `model` (the spheres' rolling friction 0.1): (all dissipation, worst balance
/// error, friction, tangential dashpot + rolling), each over the initial mechanical energy.
fn pour_with(model: ContactModel) -> (f64, f64, f64, f64) {
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -9.81));
    // A soft material keeps the step count small; the laws are the same as for metal.
    let mut m = Material::new("soft", 5e7, 0.3, 2500.0, 0.3).unwrap();
    m.rolling_friction = 0.1;
    let mat = sim.add_material(m).unwrap();
    common::small_box(&mut sim, mat);
    sim.set_dt_fraction(0.2).unwrap();
    sim.set_threads(2).unwrap();
    let e0 = energy(&sim);
    let b0 = e0.balance();
    let scale = e0.mechanical();
    let mut worst = 0.0f64;
    for _ in 0..40 {
        sim.run(500).unwrap();
        let b = energy(&sim).balance();
        worst = worst.max((b - b0).abs() / scale);
    }
    let e = energy(&sim);
    println!(
        "stiffening source: {:.2e} of the initial energy",
        e.stiffening / scale
    );
    let new_terms = (e.tangential_damping + e.rolling) / scale;
    (
        (e.damping + e.friction) / scale + new_terms,
        worst,
        e.friction / scale,
        new_terms,
    )
}

/// The contact options beyond the paper's law: each variant's dissipation is its own ledger
/// term, and the balance closes as tightly as for the paper's law.
#[test]
fn energy_balances_with_tangential_dashpots_rolling_resistance_and_mindlin_variants() {
    use grainfall::contact::{RollingModel, TangentialDamping, TangentialModel};
    let cases = [
        (
            "tsuji",
            "mindlin",
            TangentialDamping::XGammat(1.0),
            RollingModel::None,
        ),
        (
            "paper",
            "mindlin_rescale/force",
            TangentialDamping::Tsuji(Some(0.3)),
            RollingModel::ConstantTorque,
        ),
        (
            "tsuji",
            "mindlin/force",
            TangentialDamping::Tsuji(None),
            RollingModel::None,
        ),
        (
            "paper",
            "mindlin_rescale",
            TangentialDamping::None,
            RollingModel::ConstantTorque,
        ),
        (
            "paper",
            "mindlin_deresiewicz",
            TangentialDamping::None,
            RollingModel::None,
        ),
        (
            "tsuji",
            "mindlin_deresiewicz",
            TangentialDamping::Tsuji(None),
            RollingModel::ConstantTorque,
        ),
        (
            "tsuji",
            "mindlin",
            TangentialDamping::Tsuji(None),
            RollingModel::Sds {
                k_roll: 2e3,
                gamma_roll: 0.05,
            },
        ),
    ];
    for (damping, tangential, td, rolling) in cases {
        let model = ContactModel {
            damping: DampingModel::from_name(damping, 0.1).unwrap(),
            tangential: TangentialModel::from_name(tangential).unwrap(),
            tangential_damping: td,
            rolling,
            ..Default::default()
        };
        let (dissipated, drift, friction, new_terms) = pour_with(model);
        println!("{damping} {tangential} {td:?} {rolling:?}: dissipated {dissipated:.3} (friction {friction:.3}, tangential dashpot + rolling {new_terms:.3}), worst balance error {drift:.2e}");
        assert!(dissipated > 0.2, "too little dissipated ({dissipated})");
        if td.is_some() || rolling != RollingModel::None {
            assert!(
                new_terms > 0.002,
                "the new terms took only {new_terms}: not tested"
            );
        }
        assert!(
            drift < 0.005,
            "{damping} {tangential}: energy balance off by {drift}"
        );
    }
}

#[test]
fn energy_balances_with_the_papers_damping() {
    let (dissipated, drift, friction) = pour(DampingModel::from_name("paper", 0.05).unwrap());
    println!("paper damping: dissipated {dissipated:.3} of the initial energy (friction {friction:.3}), worst balance error {drift:.2e}");
    assert!(
        dissipated > 0.2,
        "too little dissipated ({dissipated}) for a meaningful test"
    );
    assert!(
        friction > 0.01,
        "friction dissipation {friction} too small to be tested"
    );
    assert!(drift < 0.005, "energy balance off by {drift}");
}

#[test]
fn energy_balances_with_a_contact_dashpot() {
    let (dissipated, drift, _) = pour(DampingModel::from_name("tsuji", 0.1).unwrap());
    println!("tsuji dashpot: dissipated {dissipated:.3}, worst balance error {drift:.2e}");
    assert!(dissipated > 0.2, "too little dissipated ({dissipated})");
    assert!(drift < 0.005, "energy balance off by {drift}");
}

#[test]
fn undamped_frictionless_pour_conserves_energy() {
    let model = ContactModel {
        damping: DampingModel::None,
        tangential: grainfall::contact::TangentialModel::Frictionless,
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -9.81));
    let mat = sim
        .add_material(Material::new("soft", 5e7, 0.3, 2500.0, 0.0).unwrap())
        .unwrap();
    sim.walls
        .add_box(Vec3::ZERO, Vec3::new(0.03, 0.03, 0.2))
        .unwrap();
    LatticeFill {
        count: 200,
        radius: 0.002,
        spread: 0.1,
        lo: Vec3::new(0.0, 0.0, 0.005),
        hi_xy: (0.03, 0.03),
        spacing: 1.05,
        velocity: 0.05,
        seed: 3,
    }
    .apply(&mut sim, mat)
    .unwrap();
    sim.set_dt_fraction(0.2).unwrap();
    let b0 = energy(&sim).balance();
    let scale = energy(&sim).mechanical();
    sim.run(10_000).unwrap();
    let drift = (energy(&sim).balance() - b0).abs() / scale;
    println!("conservative pour: energy drift {drift:.2e}");
    assert!(drift < 1e-3, "energy drift {drift}");
}
