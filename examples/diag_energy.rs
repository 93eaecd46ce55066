use grainfall::contact::{ContactModel, DampingModel, TangentialModel};
use grainfall::observe::energy;
use grainfall::protocol::pile::LatticeFill;
use grainfall::{Material, Simulation, Vec3};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let damping = DampingModel::from_name(&args[1], args[2].parse().unwrap()).unwrap();
    let fric: f64 = args[3].parse().unwrap();
    let frac: f64 = args[4].parse().unwrap();
    let normal = if std::env::var("HOOKE").is_ok() { grainfall::contact::NormalModel::Hooke(grainfall::contact::Hooke::new(2e3).unwrap()) } else { Default::default() };
    let model = ContactModel { damping, normal, tangential: if fric > 0.0 { TangentialModel::default() } else { TangentialModel::Frictionless } };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -9.81));
    let mat = sim.add_material(Material::new("soft", 5e7, 0.3, 2500.0, fric).unwrap()).unwrap();
    sim.walls.add_box(Vec3::ZERO, Vec3::new(0.03, 0.03, 0.2)).unwrap();
    LatticeFill { count: 300, radius: 0.002, spread: std::env::var("SPREAD").map(|v| v.parse().unwrap()).unwrap_or(0.1), lo: Vec3::new(0.0, 0.0, 0.005), hi_xy: (0.03, 0.03), spacing: 1.05, velocity: std::env::var("VEL").map(|v| v.parse().unwrap()).unwrap_or(0.05), seed: 7 }.apply(&mut sim, mat).unwrap();
    sim.set_dt_fraction(frac).unwrap();
    let e0 = energy(&sim);
    let b0 = e0.balance();
    let scale = e0.mechanical();
    let steps = (20000.0 * 0.2 / frac) as u64;
    for _ in 0..20 {
        sim.run(steps / 20).unwrap();
        let e = energy(&sim);
        println!("t={:.4} mech {:.4} el {:.4} damp {:.4} fric {:.4} stiff {:+.4} bal_err {:+.5}", sim.time, e.mechanical()/scale, e.elastic/scale, e.damping/scale, e.friction/scale, e.stiffening/scale, (e.balance()-b0)/scale);
    }
}
