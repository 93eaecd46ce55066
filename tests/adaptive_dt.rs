//! The adaptive time step is safe: over a conservative pour (frictionless, undamped), where the
//! collisions set the step, its energy drift stays within the fixed step's (0.2 t_R). In a
//! dense packing, where it is worth having, it takes larger steps than the fixed one, and its
//! energy error grows no more than velocity Verlet's dt² law allows for those steps.

use crate::common;
use grainfall::contact::{ContactModel, DampingModel};
use grainfall::observe::energy;
use grainfall::{Material, Simulation, Vec3};

/// Pours 300 soft spheres for `t_end` s; returns (worst relative energy drift, steps, dt range).
fn pour(adaptive: Option<f64>, t_end: f64) -> (f64, u64, (f64, f64)) {
    let model = ContactModel {
        damping: DampingModel::None,
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -9.81));
    let mat = sim
        .add_material(Material::new("soft", 5e7, 0.3, 2500.0, 0.0).unwrap())
        .unwrap();
    common::small_box(&mut sim, mat);
    let dt0 = sim.set_dt_fraction(0.2).unwrap();
    sim.set_adaptive_dt(adaptive).unwrap();
    sim.set_threads(1).unwrap();
    let e0 = energy(&sim);
    let (b0, scale) = (e0.balance(), e0.mechanical());
    let mut worst = 0.0f64;
    while sim.time < t_end {
        sim.run(100).unwrap();
        worst = worst.max((energy(&sim).balance() - b0).abs() / scale);
    }
    (worst, sim.steps, sim.dt_range.unwrap_or((dt0, dt0)))
}

#[test]
fn adaptive_step_drifts_no_more_than_the_fixed_step() {
    let t_end = 0.12;
    let (fixed, fixed_steps, (dt, _)) = pour(None, t_end);
    let (adaptive, steps, (lo, hi)) = pour(Some(0.5), t_end);
    println!(
        "fixed dt {dt:.3e} s: drift {fixed:.2e} in {fixed_steps} steps; adaptive dt {lo:.3e} … {hi:.3e} s: drift {adaptive:.2e} in {steps} steps"
    );
    assert!(
        adaptive <= fixed,
        "adaptive drift {adaptive:.3e} > fixed {fixed:.3e}"
    );
    // The collisions are what sets the step here: it took smaller steps than the fixed one.
    assert!(lo < dt && hi < 1.5 * dt, "dt {lo:.3e} … {hi:.3e}");
}

/// A compressed lattice of the paper's aluminium under the paper's gravity, undamped and
/// frictionless, for `t_end` s: (worst relative drift of the energy balance, steps, dt range).
fn packing(adaptive: Option<f64>, t_end: f64) -> (f64, u64, (f64, f64)) {
    let model = ContactModel {
        damping: DampingModel::None,
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -9.81e-3));
    let mut al = Material::paper_aluminium();
    al.friction = 0.0;
    let mat = sim.add_material(al).unwrap();
    grainfall::protocol::pile::compressed_lattice(&mut sim, mat, 500, 0.004, 10, 10, 1e-4, 3)
        .unwrap();
    let dt0 = sim.set_dt_fraction(0.2).unwrap();
    sim.set_adaptive_dt(adaptive).unwrap();
    sim.set_threads(1).unwrap();
    sim.run(1).unwrap();
    let b0 = energy(&sim).balance();
    // Relative to the largest energy that moves (kinetic + elastic), not to the potential.
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    while sim.time < t_end {
        sim.run(50).unwrap();
        let e = energy(&sim);
        scale = scale.max(e.kinetic + e.rotational + e.elastic);
        worst = worst.max((e.balance() - b0).abs());
    }
    (worst / scale, sim.steps, sim.dt_range.unwrap_or((dt0, dt0)))
}

#[test]
fn in_a_dense_packing_the_adaptive_step_is_larger_within_the_dt2_law() {
    let t_end = 0.1;
    let (fixed, fixed_steps, (dt, _)) = packing(None, t_end);
    let (adaptive, steps, (lo, hi)) = packing(Some(0.5), t_end);
    println!(
        "fixed dt {dt:.3e} s: drift {fixed:.2e} in {fixed_steps} steps; adaptive dt {lo:.3e} … {hi:.3e} s: drift {adaptive:.2e} in {steps} steps"
    );
    // Larger steps than the fixed one: fewer of them, and dt above 0.2 t_R.
    assert!(hi > 1.2 * dt, "dt never grew beyond {hi:.3e}");
    assert!(
        (steps as f64) < 0.85 * fixed_steps as f64,
        "{steps} steps, fixed {fixed_steps}"
    );
    // Velocity Verlet's energy error grows as dt²: larger steps may not do worse than that.
    let bound = fixed * (hi / dt).powi(2);
    assert!(
        adaptive <= bound,
        "adaptive drift {adaptive:.3e} > fixed {fixed:.3e} x (dt ratio)² = {bound:.3e}"
    );
}
