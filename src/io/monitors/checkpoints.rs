//! Checkpoints of a run: when they are written (the policy), and the monitor that writes them
//! with the state of the outputs it wraps, so that a resumed run continues its files exactly.

use super::{Monitors, Output};
use crate::error::{Error, Result};
use crate::io::checkpoint::{self, Checkpointed, OutputState};
use crate::io::scenario::Scenario;
use crate::protocol::prepare::PreparationReport;
use crate::protocol::{Monitor, PhaseReport, Progress, ResumePoint};
use crate::sim::Simulation;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// When checkpoints are written: at the first resumable point (the start of each protocol),
/// every `every_steps` steps, every `every_wall` of wall-clock time, and as soon as `stop` is
/// set (by SIGINT/SIGTERM), after which the run stops with [`Error::Interrupted`].
pub struct Policy {
    every_steps: u64,
    every_wall: Option<Duration>,
    next_step: u64,
    last: Instant,
    first: bool,
    stop: Arc<AtomicBool>,
}

impl Policy {
    /// Every `every_steps` steps (0: not by steps) and every `every_wall_s` wall-clock seconds
    /// (0: not by time); `stop` asks for a last checkpoint.
    pub fn new(every_steps: u64, every_wall_s: f64, stop: Arc<AtomicBool>) -> Policy {
        Policy {
            every_steps,
            every_wall: (every_wall_s > 0.0).then(|| Duration::from_secs_f64(every_wall_s)),
            next_step: 0,
            last: Instant::now(),
            first: true,
            stop,
        }
    }

    /// The policy of a scenario's `[checkpoint]` section.
    pub fn of(sc: &Scenario, stop: Arc<AtomicBool>) -> Policy {
        Policy::new(sc.checkpoint.every_steps, sc.checkpoint.every_wall_s, stop)
    }

    /// Whether a checkpoint is due at step `steps`.
    pub fn due(&self, steps: u64) -> bool {
        self.first
            || self.stop.load(Ordering::Relaxed)
            || (self.every_steps > 0 && steps >= self.next_step)
            || self.every_wall.is_some_and(|d| self.last.elapsed() >= d)
    }

    /// Records a checkpoint written at step `steps`.
    fn written(&mut self, steps: u64) {
        self.first = false;
        self.last = Instant::now();
        if let Some(k) = steps.checked_div(self.every_steps) {
            self.next_step = (k + 1).saturating_mul(self.every_steps);
        }
    }

    fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// Writes the checkpoint file of a run, with the state of its outputs (`outputs`, which it
/// passes every report on to). The file holds the command and scenario (for the resume
/// check), the preparation report of a drop's sample, the outputs' [`OutputState`], the
/// protocol's state and the simulation.
pub struct Checkpoints<'a, P: Checkpointed> {
    path: PathBuf,
    command: String,
    scenario: Scenario,
    preparation: Option<PreparationReport>,
    policy: Policy,
    outputs: Monitors<'a, P>,
    log: bool,
    last_written: Option<(u64, usize, f64)>,
    /// Whether the point `checkpoint_due` last said yes to is a checkpoint by the policy
    /// (true until asked, so that a direct `checkpoint` call writes one) ...
    file_due: bool,
    /// ... and whether an output wants to look at its state ([`Output::wants_state`]).
    look_due: bool,
}

impl<'a, P: Checkpointed> Checkpoints<'a, P> {
    /// Checkpoints of `command` run with `scenario` to `path` by `policy`, around `outputs`;
    /// `preparation` is the report of a drop's sample (None while preparing).
    pub fn new(
        path: &Path,
        command: &str,
        scenario: &Scenario,
        preparation: Option<PreparationReport>,
        policy: Policy,
        outputs: Monitors<'a, P>,
    ) -> Self {
        Checkpoints {
            path: path.to_path_buf(),
            command: command.into(),
            scenario: scenario.clone(),
            preparation,
            policy,
            outputs,
            log: false,
            last_written: None,
            file_due: true,
            look_due: false,
        }
    }

    /// Prints a line for every checkpoint written (size and time) to stderr.
    pub fn logged(mut self, log: bool) -> Self {
        self.log = log;
        self
    }

    /// The checkpoint file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Step, size (bytes) and write time (s) of the last checkpoint written, if any.
    pub fn last_written(&self) -> Option<(u64, usize, f64)> {
        self.last_written
    }
}

impl<P: Checkpointed> Monitor<P> for Checkpoints<'_, P> {
    fn progress(&mut self, p: &Progress, sim: &Simulation) {
        self.outputs.progress(p, sim);
    }
    fn phase_done(&mut self, report: &PhaseReport) {
        self.outputs.phase_done(report);
    }
    fn snapshot(&mut self, label: &str, sim: &Simulation) {
        self.outputs.snapshot(label, sim);
    }
    fn series_row(&mut self, row: &P::Row) {
        self.outputs.series_row(row);
    }
    fn checkpoint_due(&mut self, steps: u64) -> bool {
        self.file_due = self.policy.due(steps);
        self.look_due = self.outputs.wants_state(steps);
        self.file_due || self.look_due
    }
    fn checkpoint(&mut self, point: ResumePoint<P>) -> Result<()> {
        // An output's look (a snapshot at a given time) comes first, so that a checkpoint at
        // the same point saves it.
        if std::mem::take(&mut self.look_due) {
            self.outputs.look(point)?;
        }
        if !std::mem::replace(&mut self.file_due, true) {
            return Ok(());
        }
        // The outputs first flush their files, so the checkpoint never runs ahead of them.
        self.outputs.checkpoint(point)?;
        let mut out = OutputState::default();
        self.outputs.save(&mut out);
        let sim = point.sim;
        let t = Instant::now();
        let bytes = checkpoint::encode(
            &self.command,
            &self.scenario,
            self.preparation.as_ref(),
            &out,
            point,
        )?;
        checkpoint::save_bytes(&self.path, &bytes)?;
        let secs = t.elapsed().as_secs_f64();
        self.last_written = Some((sim.steps, bytes.len(), secs));
        self.policy.written(sim.steps);
        if self.log {
            eprintln!(
                "checkpoint at step {}: {} bytes in {:.1} ms",
                sim.steps,
                bytes.len(),
                1e3 * secs
            );
        }
        if self.policy.stopping() {
            return Err(Error::Interrupted {
                step: sim.steps,
                message: format!(
                    "checkpoint written to {}; continue with the same command and --resume",
                    self.path.display()
                ),
            });
        }
        Ok(())
    }
    fn finished(&mut self, sim: &Simulation, result: &P::Result) -> Result<()> {
        self.outputs.finished(sim, result)
    }
}

/// Removes a finished run's checkpoint (none there is fine).
pub fn remove(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::Other(format!(
            "cannot remove {}: {e}",
            path.display()
        ))),
    }
}

/// Name of the checkpoint file in a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// Checks that folder `dir` can be created and written, before any work starts.
pub fn probe_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        Error::Other(format!(
            "cannot create output folder {}: {e}",
            dir.display()
        ))
    })?;
    let probe = dir.join(".grainfall-write-test");
    crate::io::sample::write_atomic(&probe, b"ok").map_err(|e| {
        Error::Other(format!(
            "output folder {} is not writable: {e}",
            dir.display()
        ))
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Removes the temporary files a killed run may have left in `dir` and `dir/vtk` (names
/// `.NAME.PID-K-NS.tmp.EXT`, see [`crate::io::temp_path_for`]); with `only`, just those of
/// the files named there (and nothing in `dir/vtk`).
pub fn remove_stale_temps(dir: &Path, only: Option<&[String]>) {
    let own = |name: &str| match only {
        None => true,
        Some(files) => files.iter().any(|f| {
            name.strip_prefix('.')
                .and_then(|n| n.strip_prefix(f.as_str()))
                .and_then(|n| n.strip_prefix('.'))
                .is_some_and(|n| n.starts_with(|c: char| c.is_ascii_digit()))
        }),
    };
    let dirs = match only {
        None => vec![dir.to_path_buf(), dir.join("vtk")],
        Some(_) => vec![dir.to_path_buf()],
    };
    for d in dirs {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with('.') && name.contains(".tmp") && own(&name) && e.path().is_file() {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Where a command starts.
pub enum StartPoint {
    /// From the beginning.
    Fresh,
    /// From a checkpoint.
    Resume(Box<crate::io::checkpoint::Checkpoint>),
    /// Nothing to do: the run finished.
    Finished,
}

/// Decides where a command starts: `cp_path` is its checkpoint, `done` a file that exists once
/// it has finished, `resume` whether `--resume` was given. Returns the start and a line for
/// the user saying why (None: nothing to say). Without `resume`, an existing checkpoint is an
/// error (the run would overwrite it); with it, the run's own stale temporary files go and the
/// checkpoint must match `command` and `sc`.
pub fn start_point(
    cp_path: &Path,
    done: &Path,
    resume: bool,
    command: &str,
    sc: &Scenario,
) -> Result<(StartPoint, Option<String>)> {
    let exists = cp_path.exists();
    if resume {
        if let Some(dir) = cp_path.parent() {
            // A sample's folder is shared with other samples (and other tasks of a sweep):
            // only this run's own temporaries go.
            let own = (command == "prepare").then(|| {
                [cp_path, done]
                    .iter()
                    .filter_map(|p| p.file_name())
                    .map(|n| n.to_string_lossy().to_string())
                    .collect::<Vec<_>>()
            });
            remove_stale_temps(dir, own.as_deref());
        }
    }
    if !resume {
        if exists {
            return Err(Error::Other(format!(
                "{} holds the checkpoint of an interrupted run: add --resume to continue it, or delete it to start over",
                cp_path.display()
            )));
        }
        return Ok((StartPoint::Fresh, None));
    }
    if !exists {
        if done.exists() {
            let why = format!(
                "{} exists and there is no checkpoint: the run finished, nothing to resume",
                done.display()
            );
            return Ok((StartPoint::Finished, Some(why)));
        }
        let why = format!(
            "no checkpoint at {}: starting from the beginning",
            cp_path.display()
        );
        return Ok((StartPoint::Fresh, Some(why)));
    }
    let cp = crate::io::checkpoint::Checkpoint::load(cp_path)?;
    cp.check_resumable(command, sc, &cp_path.display().to_string())?;
    let why = format!(
        "resuming from {} at step {}",
        cp_path.display(),
        cp.sim.steps
    );
    Ok((StartPoint::Resume(Box::new(cp)), Some(why)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::checkpoint::{Checkpoint, Stage};
    use crate::io::monitors::series::SeriesCsv;
    use crate::io::monitors::tests::{row, temp_dir};
    use crate::protocol::drop::DropTest;
    use crate::protocol::prepare::{start_prepare, Preparation};

    fn tiny() -> Scenario {
        let mut sc = Scenario::default();
        sc.particles.count = 30;
        sc.container.width_mm = 30.0;
        sc.container.depth_mm = 30.0;
        sc.container.height_mm = 30.0;
        sc.preparation.top_wall_raised_mm = 100.0;
        sc
    }

    #[test]
    fn the_policy_counts_steps_and_a_stop_interrupts_after_writing() {
        let dir = temp_dir("checkpoints");
        let sc = tiny();
        let (sim, state) = start_prepare(&sc.preparation_settings().unwrap()).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let path = dir.join("checkpoint.bin");
        let mut c = Checkpoints::<Preparation>::new(
            &path,
            "prepare",
            &sc,
            None,
            Policy::new(100, 0.0, Arc::clone(&stop)),
            Monitors::new(),
        );
        // The first resumable point is always due; then every 100 steps.
        assert!(c.checkpoint_due(0));
        c.checkpoint(ResumePoint {
            sim: &sim,
            state: &state,
        })
        .unwrap();
        assert!(!c.checkpoint_due(0) && !c.checkpoint_due(99) && c.checkpoint_due(100));
        let cp = Checkpoint::load(&path).unwrap();
        assert!(matches!(cp.stage, Stage::Prepare(_)));
        assert_eq!(cp.command, "prepare");
        cp.check_resumable("prepare", &sc, "cp").unwrap();
        assert_eq!(c.last_written().unwrap().0, sim.steps);
        // A stop asks at once, writes, and ends the run with Interrupted.
        stop.store(true, Ordering::Relaxed);
        assert!(c.checkpoint_due(1));
        let e = c
            .checkpoint(ResumePoint {
                sim: &sim,
                state: &state,
            })
            .unwrap_err();
        assert!(matches!(e, Error::Interrupted { .. }), "{e}");
        assert!(e.to_string().contains("--resume"), "{e}");
        remove(&path).unwrap();
        remove(&path).unwrap();
        assert!(!path.exists());
    }

    #[test]
    fn a_checkpoint_holds_the_outputs_it_wraps() {
        let dir = temp_dir("checkpoints-outputs");
        let sc = tiny();
        let settings = sc.preparation_settings().unwrap();
        let (sim, _) = start_prepare(&settings).unwrap();
        let sim = crate::protocol::drop::start_drop(
            sim,
            &sc.drop_settings().unwrap(),
            &mut crate::protocol::Quiet,
        )
        .unwrap();
        let (sim, state) = sim;
        let path = dir.join("checkpoint.bin");
        let series = SeriesCsv::create(&dir, &OutputState::default()).unwrap();
        let mut c = Checkpoints::<DropTest>::new(
            &path,
            "drop",
            &sc,
            Some(PreparationReport::default()),
            Policy::new(0, 0.0, Arc::new(AtomicBool::new(false))),
            Monitors::new().with(series),
        );
        c.series_row(&row(0.0));
        c.series_row(&row(1.0));
        c.checkpoint(ResumePoint {
            sim: &sim,
            state: &state,
        })
        .unwrap();
        let cp = Checkpoint::load(&path).unwrap();
        assert_eq!(cp.output.series_rows, vec![row(0.0), row(1.0)]);
        assert!(matches!(cp.stage, Stage::Drop(_)));
        // series.csv was flushed before the checkpoint was written.
        let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
        assert_eq!(text.lines().count(), 3);
    }

    #[test]
    fn an_output_can_look_at_a_point_without_a_checkpoint_there() {
        use crate::io::monitors::vtk::VtkSnapshots;
        let dir = temp_dir("checkpoints-look");
        let sc = tiny();
        let (sim, _) = start_prepare(&sc.preparation_settings().unwrap()).unwrap();
        let (mut sim, state) = crate::protocol::drop::start_drop(
            sim,
            &sc.drop_settings().unwrap(),
            &mut crate::protocol::Quiet,
        )
        .unwrap();
        let path = dir.join("checkpoint.bin");
        let root_l = sc.physics.mass_scaling.sqrt();
        let dt = sim.params.dt / root_l;
        let vtk = VtkSnapshots::create(&dir, &OutputState::default(), root_l)
            .unwrap()
            .at_real_times(&[10.0 * dt]);
        let mut c = Checkpoints::<DropTest>::new(
            &path,
            "drop",
            &sc,
            Some(PreparationReport::default()),
            Policy::new(0, 0.0, Arc::new(AtomicBool::new(false))),
            Monitors::new().with(vtk),
        );
        c.snapshot("start", &sim);
        // The first point: a checkpoint by the policy, no snapshot yet.
        assert!(c.checkpoint_due(sim.steps));
        c.checkpoint(ResumePoint {
            sim: &sim,
            state: &state,
        })
        .unwrap();
        assert!(path.is_file());
        remove(&path).unwrap();
        sim.run(8).unwrap();
        assert!(!c.checkpoint_due(sim.steps));
        sim.run(2).unwrap();
        // At 10 steps the snapshot is due, a checkpoint is not.
        assert!(c.checkpoint_due(sim.steps));
        c.checkpoint(ResumePoint {
            sim: &sim,
            state: &state,
        })
        .unwrap();
        assert!(!path.exists(), "no checkpoint file at a look-only point");
        assert!(dir.join("vtk/particles_0001_time.vtp").is_file());
        assert!(!c.checkpoint_due(sim.steps + 100));
    }
}
