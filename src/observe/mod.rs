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
