//! The state after 1000 steps of a 2000-sphere pile is bit-identical with 1, 2 and 3 worker
//! threads (forces are summed in an order fixed by the data, never by the threads), through
//! neighbour-list rebuilds and a moving wall.

mod common;

use grainfall::contact::ContactModel;
use grainfall::particles::ParticleSet;
use grainfall::protocol::pile::compressed_lattice;
use grainfall::{Material, Simulation, Vec3};

fn pile(threads: usize) -> Simulation {
    let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81e-3));
    let m = sim.add_material(Material::paper_aluminium()).unwrap();
    // A slightly compressed 10 x 10 x 20 lattice in a box that fits it exactly: every sphere
    // touches its neighbours and the walls, and random velocities stir it.
    compressed_lattice(&mut sim, m, 2000, 0.004, 10, 10, 0.05, 11).unwrap();
    // The top wall is drawn up, which also forces neighbour-list rebuilds mid-run.
    sim.walls.by_name_mut("top").unwrap().velocity = Vec3::new(0.0, 0.0, 0.02);
    sim.set_dt_fraction(0.2).unwrap();
    sim.set_threads(threads).unwrap();
    sim.run(1000).unwrap();
    sim
}

fn bits(s: &Simulation) -> Vec<u64> {
    let mut v = common::sphere_bits(s, &[ParticleSet::pos, ParticleSet::vel, ParticleSet::omega]);
    v.extend(common::history_bits(s, false, false));
    v.push(s.ledger.damping.to_bits());
    v.push(s.ledger.friction.to_bits());
    v
}

#[test]
fn one_two_and_three_threads_give_identical_bits() {
    let a = pile(1);
    let c = grainfall::observe::coordination(&a);
    println!(
        "contacts per sphere {:.2} (walls {:.2}), neighbour builds {}",
        c.particles, c.walls, a.contacts.builds
    );
    assert!(c.particles > 1.0, "the pile must be in contact");
    assert!(
        a.contacts.builds > 1,
        "the run must rebuild the neighbour list"
    );
    let ba = bits(&a);
    assert!(ba == bits(&pile(2)), "1 and 2 threads differ");
    assert!(ba == bits(&pile(3)), "1 and 3 threads differ");
}
