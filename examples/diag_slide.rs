use grainfall::contact::{ContactModel, DampingModel};
use grainfall::observe::energy;
use grainfall::walls::Wall;
use grainfall::{Material, Simulation, Vec3};
fn main() {
    let g = 9.81;
    let mut mat = Material::paper_aluminium();
    mat.density = 2700.0;
    let model = ContactModel { damping: DampingModel::None, ..Default::default() };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -g));
    let m = sim.add_material(mat.clone()).unwrap();
    sim.walls.add(Wall::new("floor", Vec3::ZERO, Vec3::Z).unwrap());
    let r: f64 = 0.004;
    let mass = mat.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let e_star = mat.shear_modulus / (1.0 - mat.poisson);
    let delta = (mass * g / (4.0 / 3.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let s = sim.add_sphere(Vec3::new(0.0, 0.0, r - delta), r, m).unwrap();
    let v0 = 0.1;
    sim.particles.vel[s] = Vec3::new(v0, 0.0, 0.0);
    // optional: spin about z or a sphere-sphere version
    let frac: f64 = std::env::args().nth(1).map(|a| a.parse().unwrap()).unwrap_or(0.2);
    sim.set_dt_fraction(frac).unwrap();
    let e0 = energy(&sim);
    let ke0 = 0.5 * mass * v0 * v0;
    sim.run((0.05 / sim.params.dt) as u64).unwrap();
    let e = energy(&sim);
    println!("friction {:.6e} expected {:.6e} ratio {:.6}; balance err {:.3e}", e.friction, ke0 * 2.0 / 7.0, e.friction / (ke0 * 2.0 / 7.0), (e.balance() - e0.balance()) / ke0);
}
