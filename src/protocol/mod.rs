//! Study protocols written on the engine's public API: a user could write another the same way.
//!
//! Protocols never touch files or terminals; they report through a [`Monitor`], whose methods
//! all default to doing nothing (the command line implements one with progress bars and
//! writers).

pub mod drop;
pub mod impact;
pub mod pile;
pub mod prepare;
pub mod servo;
pub mod setup;
pub mod validate;

use crate::error::Result;
use crate::sim::Simulation;
use serde::Serialize;

/// Progress of one protocol phase, for progress bars.
#[derive(Clone, Debug)]
pub struct Progress<'a> {
    /// Phase name.
    pub phase: &'a str,
    /// Steps taken in this phase.
    pub steps: u64,
    /// Most steps the phase may take (for a time-left estimate).
    pub max_steps: u64,
    /// Latest unbalanced force ratio (infinite before any contact).
    pub ratio: f64,
}

/// What a protocol measured at the end of one phase.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct PhaseReport {
    /// Phase name.
    pub name: String,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time of the phase, s.
    pub sim_time_s: f64,
    /// Wall-clock time of the phase, s.
    pub wall_clock_s: f64,
    /// Unbalanced force ratio at the end.
    pub ratio: f64,
    /// Whether the equilibrium target was reached (false: stopped at the step limit).
    pub reached: bool,
    /// Normal stress on the top wall, kPa (when one is active).
    pub top_stress_kpa: Option<f64>,
    /// Normal stress on the floor, kPa.
    pub floor_stress_kpa: Option<f64>,
    /// Weight of the spheres over the floor area, kPa.
    pub weight_stress_kpa: f64,
    /// Solid fraction of the sample (column-rule height).
    pub packing_fraction: f64,
    /// Contacts per sphere (sphere-sphere).
    pub coordination: f64,
}

/// Receives a protocol's reports. Every method defaults to doing nothing.
pub trait Monitor {
    /// Called at every equilibrium check.
    fn progress(&mut self, _p: &Progress, _sim: &Simulation) {}
    /// Called when a phase ends.
    fn phase_done(&mut self, _report: &PhaseReport) {}
    /// Called when the protocol wants a snapshot of the state (`label`: e.g. "first_contact").
    fn snapshot(&mut self, _label: &str, _sim: &Simulation) {}
    /// Called with each new time-series row of a drop.
    fn series_row(&mut self, _row: &drop::SeriesRow) {}
    /// Asked at every point the protocol can be resumed from (between steps, after the
    /// observations of the last one), with the simulation's step counter: whether the monitor
    /// wants the state now. Keep it cheap: it may be asked every step.
    fn checkpoint_due(&mut self, _steps: u64) -> bool {
        false
    }
    /// Given everything needed to resume the protocol, when [`Monitor::checkpoint_due`] said
    /// yes (the state has passed the instability checks). An error stops the protocol with it
    /// (e.g. [`crate::Error::Interrupted`] once a checkpoint for a SIGINT is written).
    fn checkpoint(&mut self, _point: ResumePoint) -> Result<()> {
        Ok(())
    }
}

/// A point a protocol can be resumed from: the simulation and the protocol's own state.
#[derive(Clone, Copy)]
pub enum ResumePoint<'a> {
    /// Inside the preparation.
    Prepare {
        /// The state.
        sim: &'a Simulation,
        /// Where the preparation is.
        state: &'a prepare::PrepareState,
    },
    /// Inside a drop.
    Drop {
        /// The state.
        sim: &'a Simulation,
        /// Where the drop is.
        state: &'a drop::DropState,
    },
}

/// A monitor that ignores everything.
pub struct Quiet;
impl Monitor for Quiet {}
