use grainfall::contact::{ContactModel, DampingModel};
use grainfall::observe::energy;
use grainfall::walls::Wall;
use grainfall::{Material, Simulation, Vec3};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let target = &a[1];
    let vt: f64 = a[2].parse().unwrap();
    let frac: f64 = a[3].parse().unwrap();
    let model = ContactModel { damping: DampingModel::None, ..Default::default() };
    let mut sim = Simulation::new(model, Vec3::ZERO);
    let m = sim.add_material(Material::new("soft", 5e7, 0.3, 2500.0, 0.3).unwrap()).unwrap();
    let r = 0.002;
    let s;
    if target == "wall" {
        sim.walls.add(Wall::new("floor", Vec3::ZERO, Vec3::Z).unwrap());
        s = sim.add_sphere(Vec3::new(0.0, 0.0, r * 1.001), r, m).unwrap();
    } else {
        sim.add_sphere(Vec3::ZERO, r, m).unwrap();
        s = sim.add_sphere(Vec3::new(0.0, 0.0, 2.0 * r * 1.001), r, m).unwrap();
    }
    sim.particles.vel[s] = Vec3::new(vt, 0.0, -0.1);
    sim.particles.omega[s] = Vec3::new(0.0, 0.0, 0.0);
    sim.set_dt_fraction(frac).unwrap();
    let e0 = energy(&sim);
    let mut n = 0;
    for _ in 0..20000 { sim.step().unwrap(); if grainfall::observe::coordination(&sim).particles + grainfall::observe::coordination(&sim).walls > 0.0 { n += 1; } }
    let e = energy(&sim);
    println!("{target} vt={vt} frac={frac}: contact steps {n}, friction {:.4} stiff {:.5} bal_err {:+.3e}", e.friction / e0.mechanical(), e.stiffening / e0.mechanical(), (e.balance() - e0.balance()) / e0.mechanical());
}
