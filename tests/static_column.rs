//! A vertical column of spheres at rest on a floor under gravity: each contact carries the
//! weight of the spheres above it (within 0.5%), the floor carries all of them, and the
//! unbalanced force ratio falls below 1%.

use grainfall::contact::{ContactModel, DampingModel};
use grainfall::observe::unbalanced_force_ratio;
use grainfall::walls::Wall;
use grainfall::{Material, Simulation, Vec3};

#[test]
fn column_contacts_carry_the_weight_above() {
    let g = 9.81e-3; // the paper's scaled gravity with its scaled density
    let model = ContactModel {
        damping: DampingModel::from_name("paper", 0.3).unwrap(),
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -g));
    let m = sim.add_material(Material::paper_aluminium()).unwrap();
    sim.walls
        .add(Wall::new("floor", Vec3::ZERO, Vec3::Z).unwrap());
    let (r, n) = (0.004, 10);
    for k in 0..n {
        // just touching: the column has to settle into its overlaps
        sim.add_sphere(Vec3::new(0.0, 0.0, r + 2.0 * r * k as f64), r, m)
            .unwrap();
    }
    sim.set_dt_fraction(0.2).unwrap();
    let mut ufr = f64::INFINITY;
    let mut steps = 0;
    while steps < 400_000 {
        sim.run(1000).unwrap();
        steps += 1000;
        ufr = unbalanced_force_ratio(&sim);
        if ufr < 1e-4 {
            break;
        }
    }
    println!("unbalanced force ratio {ufr:.2e} after {steps} steps");
    assert!(ufr < 0.01, "column did not reach equilibrium: ratio {ufr}");
    let weight = sim.particles.mass[0] * g;
    let pl = sim.pipeline();
    let c = &sim.contacts;
    let mut worst = 0.0f64;
    for k in 0..c.pair_i.len() {
        let (i, j) = (c.pair_i[k] as usize, c.pair_j[k] as usize);
        let f = pl.pair_forces.get(k).force.norm();
        if pl.pair_forces.get(k).stiffness == 0.0 {
            continue;
        }
        assert_eq!(j, i + 1, "only neighbours in the column touch");
        let above = (n - 1 - i) as f64 * weight;
        let e = (f - above).abs() / above;
        worst = worst.max(e);
        assert!(e < 0.005, "contact {i}-{j}: {f} N, weight above {above} N");
    }
    let floor = -sim.walls.walls[0].force.z;
    let e = (floor - n as f64 * weight).abs() / (n as f64 * weight);
    println!("worst contact force error {worst:.2e}, floor error {e:.2e}");
    assert!(
        e < 0.005,
        "floor carries {floor} N, column weighs {} N",
        n as f64 * weight
    );
}
