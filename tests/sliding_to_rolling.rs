//! A sphere launched sliding (no spin) on a plane with friction ends up rolling at 5/7 of its
//! initial speed (within 1%), with omega R = v.

use grainfall::contact::{ContactModel, DampingModel};
use grainfall::walls::Wall;
use grainfall::{Material, Simulation, Vec3};

#[test]
fn sliding_sphere_ends_rolling_at_five_sevenths() {
    let g = 9.81;
    let mut mat = Material::paper_aluminium();
    mat.density = 2700.0; // real density with real gravity
    let model = ContactModel {
        damping: DampingModel::None,
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -g));
    let m = sim.add_material(mat.clone()).unwrap();
    sim.walls
        .add(Wall::new("floor", Vec3::ZERO, Vec3::Z).unwrap());
    let r: f64 = 0.004;
    // Start at the static Hertz overlap so there is no bounce.
    let mass = grainfall::material::sphere_mass(mat.density, r);
    let e_star = mat.shear_modulus / (1.0 - mat.poisson);
    let delta = (mass * g / (4.0 / 3.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let s = sim
        .add_sphere(Vec3::new(0.0, 0.0, r - delta), r, m)
        .unwrap();
    let v0 = 0.1;
    sim.particles.set_vel(s, Vec3::new(v0, 0.0, 0.0));
    sim.set_dt_fraction(0.2).unwrap();
    let t_slip = 2.0 * v0 / (7.0 * mat.friction * g);
    let steps = (3.0 * t_slip / sim.params.dt) as u64;
    sim.run(steps).unwrap();
    // Average over a further stretch: the tangential spring makes the rolling speed ripple.
    let (mut v, mut w, n) = (0.0, 0.0, 2000);
    for _ in 0..n {
        sim.step().unwrap();
        v += sim.particles.vel.get(s).x;
        w += sim.particles.omega.get(s).y;
    }
    let (v, w) = (v / n as f64, w / n as f64);
    let err = (v / (5.0 / 7.0 * v0) - 1.0).abs();
    println!(
        "final speed {v:.6} m/s = {:.5} v0 (5/7 = {:.5}), error {err:.2e}; omega R / v = {:.5}",
        v / v0,
        5.0 / 7.0,
        w * r / v
    );
    assert!(err < 0.01, "final speed {v} is not 5/7 of {v0}");
    assert!(
        (w * r / v - 1.0).abs() < 0.01,
        "not rolling: omega R = {}, v = {v}",
        w * r
    );
}
