//! The neighbour list is rebuilt only when it may have become wrong, and is never wrong: a
//! sample falling as a whole onto the floor keeps its sphere–sphere list (only the sphere–wall
//! list follows its absolute motion), yet at every step every touching pair and every sphere
//! touching a wall is listed. Checked against a brute-force search through the fall, the
//! impact and the bouncing.

use grainfall::contact::ContactModel;
use grainfall::protocol::pile::LatticeFill;
use grainfall::walls::Wall;
use grainfall::{Material, Simulation, Vec3};

#[test]
fn a_falling_sample_keeps_its_pair_list_and_no_contact_is_missed() {
    let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
    let m = sim.add_material(Material::paper_aluminium()).unwrap();
    let w = 0.05;
    for (name, p, n) in [
        ("floor", Vec3::ZERO, Vec3::Z),
        ("x0", Vec3::ZERO, Vec3::X),
        ("x1", Vec3::new(w, 0.0, 0.0), -Vec3::X),
        ("y0", Vec3::ZERO, Vec3::Y),
        ("y1", Vec3::new(0.0, w, 0.0), -Vec3::Y),
    ] {
        sim.walls.add(Wall::new(name, p, n).unwrap());
    }
    // Spheres apart (1.05 diameters), 10 mm above the floor, drifting slowly relative to
    // each other: they fall together, then hit the floor and each other.
    LatticeFill {
        count: 300,
        radius: 0.004,
        spread: 0.1,
        lo: Vec3::new(0.0, 0.0, 0.010),
        hi_xy: (w, w),
        spacing: 1.05,
        velocity: 0.01,
        seed: 3,
    }
    .apply(&mut sim, m)
    .unwrap();
    sim.set_dt_fraction(0.2).unwrap();
    sim.run(1).unwrap();
    let (builds0, wall_builds0) = (sim.contacts.builds, sim.pipeline().wall_builds);
    let mut touched_floor = false;
    let mut in_fall = None;
    for step in 0..2500 {
        sim.step().unwrap();
        let p = &sim.particles;
        let c = &sim.contacts;
        let listed: std::collections::HashSet<(u32, u32)> = c
            .pair_i
            .iter()
            .copied()
            .zip(c.pair_j.iter().copied())
            .collect();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let d = (p.pos(j) - p.pos(i)).norm();
                if d < p.radius[i] + p.radius[j] {
                    assert!(
                        listed.contains(&(i as u32, j as u32)),
                        "step {step}: touching pair ({i}, {j}) is not listed"
                    );
                }
            }
        }
        let wl: std::collections::HashSet<(u32, u32)> = c
            .wall_p
            .iter()
            .copied()
            .zip(c.wall_w.iter().copied())
            .collect();
        for i in 0..p.len() {
            for (k, wall) in sim.walls.walls.iter().enumerate() {
                if wall.distance(p.pos(i)) < p.radius[i] {
                    if k == 0 && !touched_floor {
                        touched_floor = true;
                        in_fall = Some((
                            sim.contacts.builds - builds0,
                            sim.pipeline().wall_builds - wall_builds0,
                        ));
                    }
                    assert!(
                        wl.contains(&(i as u32, k as u32)),
                        "step {step}: sphere {i} touches wall {} but is not listed",
                        wall.name
                    );
                }
            }
        }
    }
    let (builds, wall_builds) = in_fall.expect("the sample must reach the floor");
    println!(
        "until the first floor contact: {builds} full builds, {wall_builds} sphere-wall list builds; in all {} and {}",
        sim.contacts.builds - builds0,
        sim.pipeline().wall_builds - wall_builds0
    );
    // Falling 10 mm (up to 0.44 m/s, a displacement of half the 0.4 mm skin every 17 steps
    // at the end) needs a new wall list every few tens of steps; the spheres' relative drift
    // (0.035 m/s at most: 0.4 mm in 420 steps) a new pair list only a few times.
    assert!(
        wall_builds >= 10,
        "{wall_builds} wall-list builds in the fall"
    );
    assert!(builds <= 4, "{builds} full builds in the fall");
}
