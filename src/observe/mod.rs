//! Observers: read-only measurements of a [`Simulation`](crate::Simulation).
//!
//! None of them changes the state. Those that need forces read the pipeline's buffers of the
//! last force evaluation, which describe the current state right after a step.

pub mod energy;
pub mod height;
pub mod structure;

pub use energy::{energy, EnergyReport};
pub use height::{measure_height, HeightReport};
pub use structure::{coordination, max_overlap_ratio, unbalanced_force_ratio, Coordination};

/// A hash (FNV-1a 64) of every sphere's position, velocity and spin bits, in slot order: equal
/// hashes mean bit-identical states.
pub fn state_hash(sim: &crate::Simulation) -> u64 {
    let p = &sim.particles;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for i in 0..p.len() {
        for v in [p.pos.get(i), p.vel.get(i), p.omega.get(i)] {
            eat(v.x);
            eat(v.y);
            eat(v.z);
        }
    }
    h
}
