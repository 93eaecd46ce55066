//! Hot-kernel timings: the contact law, the neighbour build, the contact list's renumbering
//! and one whole step.
//! Run with `cargo bench --bench kernels`; prints nanoseconds per operation.

use grainfall::contact::{ContactInput, ContactModel, History};
use grainfall::material::{Material, PairProps};
use grainfall::neighbor::CellGrid;
use grainfall::protocol::pile::compressed_lattice;
use grainfall::{Simulation, Vec3};
use std::hint::black_box;
use std::time::Instant;

fn time<F: FnMut()>(name: &str, ops: u64, reps: u32, mut f: F) {
    f();
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "{name:<40} {:>10.1} ns/op  ({ops} ops, best of {reps})",
        best * 1e9 / ops as f64
    );
}

fn main() {
    let al = Material::paper_aluminium();
    let props = PairProps::between(&al, &al);
    let model = ContactModel::default();
    let n = 100_000;
    let inputs: Vec<ContactInput> = (0..n)
        .map(|k| ContactInput {
            normal: Vec3::new(0.0, (k as f64 * 0.37).sin() * 0.1, 1.0),
            overlap: 1e-8 * (1.0 + (k % 7) as f64),
            rel_velocity: Vec3::new(1e-4 * (k % 5) as f64, -2e-5, 1e-4),
            r_eff: 0.002,
            m_eff: 0.36,
            m_particle: 0.72,
            props,
            rel_spin: Vec3::new(3.0, -1.0, 0.5),
            i_red: 1e-6,
        })
        .collect();
    let mut hist = vec![History::default(); n];
    time(
        "contact law (Hertz + Mindlin + paper)",
        n as u64,
        20,
        || {
            for (c, h) in inputs.iter().zip(hist.iter_mut()) {
                black_box(model.evaluate(c, h, 2.75e-5));
            }
        },
    );

    let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81e-3));
    let m = sim.add_material(al).unwrap();
    compressed_lattice(&mut sim, m, 6000, 0.004, 15, 20, 0.001, 11).unwrap();
    sim.set_dt_fraction(0.2).unwrap();
    sim.set_threads(1).unwrap();
    let mut grid = CellGrid::default();
    let (mut pi, mut pj) = (Vec::new(), Vec::new());
    time(
        "neighbour build, 6000 spheres (per sphere)",
        6000,
        20,
        || {
            grid.build_pairs(
                &sim.particles.pos.to_vec(),
                &sim.particles.radius,
                0.0004,
                &mut pi,
                &mut pj,
            );
        },
    );
    sim.run(10).unwrap();
    // A rebuild's renumbering of the contact list (sorted again by the new slots, histories
    // following their pairs): a permutation that swaps neighbours' slots, then its inverse.
    let ns = sim.particles.len();
    let perm: Vec<u32> = (0..ns as u32)
        .map(|s| s ^ 1)
        .map(|s| s.min(ns as u32 - 1))
        .collect();
    let mut contacts = sim.contacts.clone();
    let np = contacts.num_pairs().max(1) as u64;
    time(
        "contact list renumbered, 6000 spheres (per pair)",
        2 * np,
        20,
        || {
            contacts.renumber(&perm);
            contacts.renumber(&perm);
        },
    );
    time(
        "whole step, 6000-sphere lattice (per sphere)",
        6000 * 100,
        5,
        || {
            sim.run(100).unwrap();
        },
    );
}
