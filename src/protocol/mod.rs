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

/// Serde glue for numbers of reports that may be NaN or infinite: JSON writes those as `null`,
/// and this reads a `null` back as NaN (binary formats such as sample files are unchanged).
pub mod nullable {
    use serde::{Deserialize, Deserializer};

    /// Deserializes an `f64`, a JSON `null` as NaN.
    pub fn f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        if d.is_human_readable() {
            Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
        } else {
            <f64 as Deserialize>::deserialize(d)
        }
    }
}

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
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub sim_time_s: f64,
    /// Wall-clock time of the phase, s.
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub wall_clock_s: f64,
    /// Unbalanced force ratio at the end.
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub ratio: f64,
    /// Whether the equilibrium target was reached (false: stopped at the step limit).
    pub reached: bool,
    /// Normal stress on the top wall, kPa (when one is active).
    pub top_stress_kpa: Option<f64>,
    /// Normal stress on the floor, kPa.
    pub floor_stress_kpa: Option<f64>,
    /// Weight of the spheres over the floor area, kPa.
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub weight_stress_kpa: f64,
    /// Solid fraction of the sample (column-rule height).
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub packing_fraction: f64,
    /// Contacts per sphere (sphere-sphere).
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub coordination: f64,
}

/// A protocol's own types, as its monitors see them. Each protocol names them with a marker
/// type of its own (an empty struct implementing this trait), so that this module need not
/// know its children: a new protocol declares its types in its own file and runs against any
/// [`Monitor`] of them.
pub trait Protocol {
    /// One row of its time series (`()` when it has none).
    type Row;
    /// Everything besides the simulation that a resumed run needs (saved in checkpoints).
    type State;
    /// What it measured, handed to [`Monitor::finished`] at its end.
    type Result;
}

/// Receives the reports of a protocol `P`. Every method defaults to doing nothing, so a
/// monitor implements only what it uses; several combine into one with
/// `grainfall::io::monitors::Monitors`.
pub trait Monitor<P: Protocol> {
    /// Called at every equilibrium check.
    fn progress(&mut self, _p: &Progress, _sim: &Simulation) {}
    /// Called when a phase ends.
    fn phase_done(&mut self, _report: &PhaseReport) {}
    /// Called when the protocol wants a snapshot of the state (`label`: e.g. "first_contact").
    fn snapshot(&mut self, _label: &str, _sim: &Simulation) {}
    /// Called with each new row of the protocol's time series.
    fn series_row(&mut self, _row: &P::Row) {}
    /// Asked at every point the protocol can be resumed from (between steps, after the
    /// observations of the last one), with the simulation's step counter: whether the monitor
    /// wants the state now. Keep it cheap: it may be asked every step.
    fn checkpoint_due(&mut self, _steps: u64) -> bool {
        false
    }
    /// Given everything needed to resume the protocol, when [`Monitor::checkpoint_due`] said
    /// yes (the state has passed the instability checks). An error stops the protocol with it
    /// (e.g. [`crate::Error::Interrupted`] once a checkpoint for a SIGINT is written).
    fn checkpoint(&mut self, _point: ResumePoint<P>) -> Result<()> {
        Ok(())
    }
    /// Called once when the protocol has ended, with the final state and its result (after
    /// the last snapshot and series row). An error (e.g. an output that could not be written)
    /// is the protocol's error.
    fn finished(&mut self, _sim: &Simulation, _result: &P::Result) -> Result<()> {
        Ok(())
    }
}

/// A point protocol `P` can be resumed from: the simulation and the protocol's own state.
pub struct ResumePoint<'a, P: Protocol> {
    /// The state.
    pub sim: &'a Simulation,
    /// Where the protocol is.
    pub state: &'a P::State,
}

impl<P: Protocol> Clone for ResumePoint<'_, P> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<P: Protocol> Copy for ResumePoint<'_, P> {}

/// A monitor that ignores everything.
pub struct Quiet;
impl<P: Protocol> Monitor<P> for Quiet {}
