//! Mass scaling (spec section 1): density x1000 with gravity /1000 (and dt = 0.2 t_R, which
//! grows by sqrt(1000)) gives the same trajectory with time stretched by sqrt(1000): positions
//! match at matching steps and velocities scale by 1/sqrt(1000), to a relative 1e-6.

use grainfall::contact::{ContactModel, DampingModel};
use grainfall::protocol::pile::LatticeFill;
use grainfall::{Material, Simulation, Vec3};

fn run(scale: f64) -> Simulation {
    let model = ContactModel {
        damping: DampingModel::from_name("paper", 0.05).unwrap(),
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -9.81 / scale));
    let mut mat = Material::paper_aluminium();
    mat.density = 2700.0 * scale;
    let m = sim.add_material(mat).unwrap();
    sim.walls
        .add_box(Vec3::ZERO, Vec3::new(0.03, 0.03, 0.2))
        .unwrap();
    LatticeFill {
        count: 40,
        radius: 0.004,
        spread: 0.0,
        lo: Vec3::new(0.0, 0.0, 0.0),
        hi_xy: (0.03, 0.03),
        spacing: 1.001,
        velocity: 0.0,
        seed: 1,
    }
    .apply(&mut sim, m)
    .unwrap();
    // the same initial velocities, scaled
    for k in 0..sim.particles.len() {
        let v = Vec3::new((k % 3) as f64 - 1.0, (k % 5) as f64 - 2.0, -1.0) * (0.01 / scale.sqrt());
        sim.particles.set_vel(k, v);
    }
    sim.set_dt_fraction(0.2).unwrap();
    sim.run(3000).unwrap();
    sim
}

#[test]
fn scaled_and_unscaled_runs_follow_the_same_path() {
    let a = run(1.0);
    let b = run(1000.0);
    let ratio = b.params.dt / a.params.dt;
    assert!(
        (ratio / 1000f64.sqrt() - 1.0).abs() < 1e-12,
        "dt ratio {ratio}"
    );
    let (mut ex, mut ev) = (0.0f64, 0.0f64);
    let vscale = a.particles.vel.iter().map(|v| v.norm()).fold(0.0, f64::max);
    for i in 0..a.particles.len() {
        ex = ex.max((a.particles.pos.get(i) - b.particles.pos.get(i)).norm() / 0.004);
        ev = ev.max(
            (a.particles.vel.get(i) - b.particles.vel.get(i) * 1000f64.sqrt()).norm() / vscale,
        );
    }
    println!(
        "after 3000 steps: position error {ex:.2e} radii, velocity error {ev:.2e}; contacts {}",
        grainfall::observe::coordination(&a).particles
    );
    // The path must go through contacts with damping and friction at work.
    assert!(
        a.ledger.damping > 0.0 && a.ledger.friction > 0.0,
        "no contact dissipation: {:?}",
        a.ledger
    );
    assert!(ex < 1e-6 && ev < 1e-6, "position {ex}, velocity {ev}");
}
