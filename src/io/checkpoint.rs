//! Checkpoint files: everything a long command needs to continue a run exactly where it was
//! stopped, so that a resumed run ends bit-identical to one never interrupted.
//!
//! A checkpoint holds the program version, the command and its scenario, the protocol's stage
//! and progress ([`Stage`]), the simulation (spheres, walls and their motion, contacts with
//! their tangential history, the neighbour-list state, the step counter, the energy ledger),
//! the preparation report of a drop's sample and the state of the run folder's writers
//! ([`OutputState`]: the series rows and snapshots so far). The protocols draw no random
//! numbers after placement, so there is no generator state to keep.
//!
//! The layout is the sample file's (magic line, format version, payload length, FNV-1a
//! checksum, postcard payload) with the magic `GRAINFALL-CHECKPOINT\n`. Files are written
//! through [`crate::io::write_atomically`]: the previous checkpoint stays in place until the
//! new one is complete.

use crate::error::{Error, Result};
use crate::io::sample::{decode_framed, encode_framed};
use crate::io::scenario::Scenario;
use crate::io::vtk::PvdIndex;
use crate::math::Vec3;
use crate::pipeline::{ForceColumns, ObservedForces};
use crate::protocol::drop::{DropState, DropTest, SeriesRow};
use crate::protocol::prepare::{Preparation, PreparationReport, PrepareState};
use crate::protocol::{Protocol, ResumePoint};
use crate::sim::Simulation;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// First bytes of a checkpoint file.
pub const MAGIC: &[u8] = b"GRAINFALL-CHECKPOINT\n";
/// Version of the checkpoint format this program writes and reads.
pub const FORMAT_VERSION: u32 = crate::format::CURRENT;

/// The protocol's stage and progress.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Stage {
    /// Inside the preparation.
    Prepare(PrepareState),
    /// Inside the drop.
    Drop(DropState),
}

/// The run folder writers' state at the checkpoint: what the outputs hold so far.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct OutputState {
    /// Rows of `series.csv` written so far (the file is rewritten from them on resume).
    pub series_rows: Vec<SeriesRow>,
    /// The VTK snapshot index so far.
    pub pvd: PvdIndex,
    /// Snapshots written so far (numbers the next one).
    pub snapshots: u32,
    /// Simulated time of the drop's release, s.
    pub t0_s: f64,
}

/// A checkpoint.
#[derive(Serialize, Deserialize)]
pub struct Checkpoint {
    /// Version of grainfall that wrote it (a resume needs the same).
    pub program_version: String,
    /// The command that wrote it (`prepare`, `drop`, `run`, `demo`).
    pub command: String,
    /// The run's scenario (with the command's overrides applied).
    pub scenario: Scenario,
    /// The preparation report of the drop's sample (None while preparing).
    pub preparation: Option<PreparationReport>,
    /// The run folder's writers.
    pub output: OutputState,
    /// The protocol's stage and progress.
    pub stage: Stage,
    /// The simulation.
    pub sim: Simulation,
    /// What observers read from the last force evaluation; [`Checkpoint::from_bytes`] moves
    /// it into `sim`, so this is empty after loading.
    pub observed: ObservedForces,
}

/// A checkpoint by reference, for writing without copying the state (encodes exactly as a
/// [`Checkpoint`]).
#[derive(Serialize)]
struct CheckpointRef<'a> {
    program_version: &'a str,
    command: &'a str,
    scenario: &'a Scenario,
    preparation: Option<&'a PreparationReport>,
    output: &'a OutputState,
    stage: StageRef<'a>,
    sim: &'a Simulation,
    observed: ObservedRef<'a>,
}

#[derive(Serialize)]
struct ObservedRef<'a> {
    pair_forces: &'a ForceColumns,
    wall_forces: &'a ForceColumns,
    resultant: &'a [Vec3],
    contacts_pp: &'a [u16],
    contacts_pw: &'a [u16],
}

/// A [`Stage`] by reference (encodes exactly as one).
#[derive(Serialize)]
pub enum StageRef<'a> {
    /// Inside the preparation.
    Prepare(&'a PrepareState),
    /// Inside the drop.
    Drop(&'a DropState),
}

/// A protocol whose state a checkpoint file can hold (one [`Stage`] per protocol).
pub trait Checkpointed: Protocol {
    /// The stage of `state`.
    fn stage(state: &Self::State) -> StageRef<'_>;
}

impl Checkpointed for Preparation {
    fn stage(state: &PrepareState) -> StageRef<'_> {
        StageRef::Prepare(state)
    }
}

impl Checkpointed for DropTest {
    fn stage(state: &DropState) -> StageRef<'_> {
        StageRef::Drop(state)
    }
}

/// Encodes a checkpoint of `point` with its header, without copying the state.
pub fn encode<P: Checkpointed>(
    command: &str,
    scenario: &Scenario,
    preparation: Option<&PreparationReport>,
    output: &OutputState,
    point: ResumePoint<P>,
) -> Result<Vec<u8>> {
    let (stage, sim) = (P::stage(point.state), point.sim);
    let empty = ForceColumns::default();
    let r = CheckpointRef {
        program_version: env!("CARGO_PKG_VERSION"),
        command,
        scenario,
        preparation,
        output,
        stage,
        sim,
        observed: {
            let pl = sim.pipeline();
            if sim.forces_current() {
                ObservedRef {
                    pair_forces: &pl.pair_forces,
                    wall_forces: &pl.wall_forces,
                    resultant: &pl.resultant,
                    contacts_pp: &pl.contacts_pp,
                    contacts_pw: &pl.contacts_pw,
                }
            } else {
                ObservedRef {
                    pair_forces: &empty,
                    wall_forces: &empty,
                    resultant: &[],
                    contacts_pp: &[],
                    contacts_pw: &[],
                }
            }
        },
    };
    let payload = postcard::to_stdvec(&r)
        .map_err(|e| Error::Other(format!("cannot encode checkpoint: {e}")))?;
    Ok(encode_framed(MAGIC, FORMAT_VERSION, &payload))
}

impl Checkpoint {
    /// Encodes the checkpoint with its header.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let (c, s, p, o) = (
            &self.command,
            &self.scenario,
            self.preparation.as_ref(),
            &self.output,
        );
        let sim = &self.sim;
        // (`observed` is in `sim` after loading: encode writes it from there.)
        match &self.stage {
            Stage::Prepare(state) => encode(c, s, p, o, ResumePoint::<Preparation> { sim, state }),
            Stage::Drop(state) => encode(c, s, p, o, ResumePoint::<DropTest> { sim, state }),
        }
    }

    /// Decodes a checkpoint; `name` is used in error messages. The frame, the checksum and the
    /// state's consistency are checked; the program version is not (see
    /// [`Checkpoint::check_resumable`]).
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Checkpoint> {
        // A resume needs the program that wrote the checkpoint, so only this layout is read.
        let (payload, _) = decode_framed(
            bytes,
            MAGIC,
            FORMAT_VERSION..=FORMAT_VERSION,
            "checkpoint",
            name,
        )?;
        Checkpoint::from_payload(payload).map_err(|e| Error::Other(format!("{name}: {e}")))
    }

    /// Decodes the payload of a checkpoint file (no frame) and checks it; public for fuzzing
    /// the decoder past the checksum.
    pub fn from_payload(payload: &[u8]) -> Result<Checkpoint> {
        let mut c: Checkpoint = postcard::from_bytes(payload)
            .map_err(|e| Error::Other(format!("cannot decode: {e}")))?;
        c.scenario
            .set_defaults_before(crate::format::read_version());
        c.sim.validate_state()?;
        let observed = std::mem::take(&mut c.observed);
        c.sim.restore_observed(observed)?;
        c.scenario
            .validate_stored()
            .map_err(|e| Error::Other(format!("its scenario: {e}")))?;
        // The scenario's [timestep] is not in the binary scenario; the drop's state has it.
        if let Stage::Drop(d) = &c.stage {
            if let Some(f) = d.adaptive_max_fraction {
                c.scenario.timestep.adaptive = true;
                c.scenario.timestep.max_fraction = f;
            }
        }
        if let Stage::Prepare(p) = &c.stage {
            if p.initial_radius_by_id.len() != c.sim.particles.len() {
                return Err(Error::Other(
                    "inconsistent state: initial radii do not match the spheres".into(),
                ));
            }
        }
        Ok(c)
    }

    /// Reads a checkpoint file.
    pub fn load(path: &Path) -> Result<Checkpoint> {
        let bytes = std::fs::read(path)
            .map_err(|e| Error::Other(format!("{}: cannot read: {e}", path.display())))?;
        Checkpoint::from_bytes(&bytes, &path.display().to_string())
    }

    /// Checks that this program can resume the checkpoint for `command` with `scenario`: the
    /// same program version, command and scenario (run-control settings and thread counts may
    /// differ). The error says what differs.
    pub fn check_resumable(&self, command: &str, scenario: &Scenario, name: &str) -> Result<()> {
        let here = env!("CARGO_PKG_VERSION");
        if self.program_version != here {
            return Err(Error::Other(format!(
                "{name}: written by grainfall {}, this is grainfall {here}: finish it with that version or start again without --resume",
                self.program_version
            )));
        }
        if self.command != command {
            return Err(Error::Other(format!(
                "{name}: a checkpoint of `grainfall {}`, not of `grainfall {command}`",
                self.command
            )));
        }
        let (a, b) = (self.scenario.physics_only(), scenario.physics_only());
        if a != b {
            let what = a
                .first_difference(&b)
                .unwrap_or_else(|| "(unknown field)".into());
            return Err(Error::Other(format!(
                "{name}: the scenario differs from the checkpoint's in {what}: resume with the same scenario and options as the interrupted run"
            )));
        }
        Ok(())
    }
}

/// Writes `bytes` (from [`encode`]) to `path` atomically.
pub fn save_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::io::sample::write_atomic(path, bytes)
}
