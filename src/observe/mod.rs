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

/// The measures of one state that several outputs and checks read at the same step (a drop's
/// guard, series row and stop test every 500 steps), each found once, when first asked: the
/// energy report is a pass over every sphere and contact. The state cannot change while a
/// `Look` borrows it, so each value is the one its function would give.
pub struct Look<'a> {
    sim: &'a crate::Simulation,
    energy: std::cell::OnceCell<EnergyReport>,
    ratio: std::cell::OnceCell<f64>,
    coordination: std::cell::OnceCell<Coordination>,
}

impl<'a> Look<'a> {
    /// A look at `sim` as it is now; nothing is measured yet.
    pub fn new(sim: &'a crate::Simulation) -> Look<'a> {
        Look {
            sim,
            energy: Default::default(),
            ratio: Default::default(),
            coordination: Default::default(),
        }
    }

    /// The state looked at.
    pub fn sim(&self) -> &'a crate::Simulation {
        self.sim
    }

    /// [`energy`] of the state, J.
    pub fn energy(&self) -> EnergyReport {
        *self.energy.get_or_init(|| energy(self.sim))
    }

    /// [`unbalanced_force_ratio`] of the state.
    pub fn ratio(&self) -> f64 {
        *self.ratio.get_or_init(|| unbalanced_force_ratio(self.sim))
    }

    /// [`coordination`] of the state.
    pub fn coordination(&self) -> Coordination {
        *self.coordination.get_or_init(|| coordination(self.sim))
    }
}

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
