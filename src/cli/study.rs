//! `grainfall prepare`, `drop`, `run` and `demo`: the drop-test study from the command line.

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use grainfall::io::checkpoint::Checkpointed;
use grainfall::io::checkpoint::{self, Checkpoint, OutputState, Stage};
use grainfall::io::plot::{self, Plot, RefLine, Series, Style};
use grainfall::io::sample::{write_atomic, Sample};
use grainfall::io::scenario::{paper, Scenario};
use grainfall::io::vtk::write_vtp;
use grainfall::observe::{measure_height, state_hash};
use grainfall::protocol::drop::DropTest;
use grainfall::protocol::drop::{continue_drop, start_drop, DropResult, DropState, SeriesRow};
use grainfall::protocol::prepare::Preparation;
use grainfall::protocol::prepare::{
    continue_prepare, start_prepare, PreparationReport, PrepareState,
};
use grainfall::protocol::{Monitor, PhaseReport, Progress, ResumePoint};
use grainfall::Simulation;
use indicatif::{ProgressBar, ProgressStyle};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Where a scenario comes from: a file, or `paper:SA`, `paper:SS`, `paper:TA3b`, ...
pub fn load_scenario(spec: &str) -> Result<Scenario> {
    if let Some(name) = spec.strip_prefix("paper:") {
        return match name {
            "SA" => Ok(Scenario::from_str_named(
                paper::SA_TOML,
                "scenarios/paper/sa.toml",
            )?),
            "SS" => Ok(Scenario::from_str_named(
                paper::SS_TOML,
                "scenarios/paper/ss.toml",
            )?),
            _ => paper::test(name).map_err(|e| anyhow!(e)),
        };
    }
    Ok(Scenario::from_file(Path::new(spec))?)
}

/// The built-in demo: the paper's aluminium drop at a quarter of the size (1500 spheres, the
/// cross-section halved to 65 x 65 mm so the pile keeps its height), h0 = 225 mm, beta 0.002,
/// with a quicker preparation (50000 growth steps, preparation dashpot beta 0.5).
pub fn demo_scenario() -> Scenario {
    let mut sc = Scenario::from_str_named(paper::SA_TOML, "scenarios/paper/sa.toml")
        .expect("built-in scenario is valid");
    sc.name = "demo".into();
    sc.particles.count = 1500;
    sc.container.width_mm = 65.0;
    sc.container.depth_mm = 65.0;
    sc.drop.h0_mm = 225.0;
    sc.output.vtk_every_real_s = 0.05;
    // A quicker preparation (the drop's physics is the paper's): half the growth steps and a
    // stronger preparation dashpot, so the demo finishes in a few minutes on two cores.
    sc.preparation.growth_steps = 50_000;
    sc.physics.beta_preparation = 0.5;
    sc
}

/// `--particles N`: a whole number of at least 1 (a negative number is read as a value, so the
/// answer names the option rather than an "unexpected argument").
fn parse_particles(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<i64>() {
        Ok(n) if n >= 1 => Ok(n as usize),
        Ok(_) => Err("out of range (allowed: a whole number of spheres, at least 1)".into()),
        Err(_) => Err("not a whole number (allowed: a whole number of spheres, at least 1)".into()),
    }
}

/// `--threads T`: a whole number of at least 0 (0: automatic).
fn parse_threads(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<i64>() {
        Ok(n) if n >= 0 => Ok(n as usize),
        Ok(_) => {
            Err("out of range (allowed: 0 for automatic, or a whole number of threads)".into())
        }
        Err(_) => Err(
            "not a whole number (allowed: 0 for automatic, or a whole number of threads)".into(),
        ),
    }
}

/// The damping models a drop can use, as `--damping` values (with the aliases the scenario
/// files accept); `grainfall drop --help` lists them with what each one is.
fn damping_models() -> clap::builder::PossibleValuesParser {
    use clap::builder::PossibleValue;
    clap::builder::PossibleValuesParser::new([
        PossibleValue::new("paper")
            .aliases(["mass", "mass-proportional"])
            .help("the paper's mass-proportional damping: c = 2 beta sqrt(m k) on the absolute velocity and spin of each sphere that touches something"),
        PossibleValue::new("paper-no-rotation").help("as paper, spin undamped"),
        PossibleValue::new("tsuji")
            .alias("dashpot")
            .help("Tsuji dashpot on the relative normal velocity, c_n = 2 beta sqrt(m* k_n)"),
        PossibleValue::new("tsuji-particle-mass")
            .help("as tsuji, with the particle mass instead of m*"),
        PossibleValue::new("none").help("no damping"),
    ])
}

/// Checkpoint and resume options of the long commands.
#[derive(Args, Debug, Clone)]
pub struct CheckpointArgs {
    /// Wall-clock seconds between checkpoints (default: the scenario's checkpoint.every_wall_s,
    /// 600; 0: none by time).
    #[arg(long, allow_negative_numbers = true)]
    checkpoint_every_s: Option<f64>,
    /// Steps between checkpoints (default: the scenario's checkpoint.every_steps, 0: none by
    /// step count).
    #[arg(long)]
    checkpoint_every_steps: Option<u64>,
    /// Continue the interrupted run from the checkpoint in the output folder (give the same
    /// command and options as the interrupted run). Without a checkpoint the run starts from
    /// the beginning; a finished run is left as it is.
    #[arg(long)]
    resume: bool,
}

impl CheckpointArgs {
    fn apply(&self, sc: &mut Scenario) {
        if let Some(s) = self.checkpoint_every_s {
            sc.checkpoint.every_wall_s = s;
        }
        if let Some(n) = self.checkpoint_every_steps {
            sc.checkpoint.every_steps = n;
        }
    }
}

/// Settings shared by the long commands.
#[derive(Args, Debug, Clone)]
pub struct Common {
    /// Worker threads (0: automatic: one per 1000 spheres, at most one per core). Results are
    /// identical for any number.
    #[arg(long, allow_negative_numbers = true, value_parser = parse_threads)]
    threads: Option<usize>,
    /// Override the number of spheres (the cross-section is scaled to keep the pile height).
    #[arg(long, allow_negative_numbers = true, value_parser = parse_particles)]
    particles: Option<usize>,
    /// Override the random seed of the placement (particles.seed): another seed, another
    /// packing of the same sample.
    #[arg(long)]
    seed: Option<u64>,
    #[command(flatten)]
    checkpoint: CheckpointArgs,
}

impl Common {
    fn apply(&self, sc: &mut Scenario) -> Result<()> {
        if let Some(t) = self.threads {
            sc.physics.threads = t;
        }
        self.checkpoint.apply(sc);
        if let Some(seed) = self.seed {
            sc.particles.seed = seed;
        }
        if let Some(n) = self.particles {
            if n == 0 {
                bail!("--particles must be at least 1");
            }
            let f = (n as f64 / sc.particles.count as f64).sqrt();
            sc.particles.count = n;
            sc.container.width_mm *= f;
            sc.container.depth_mm *= f;
        }
        sc.validate()?;
        Ok(())
    }
}

/// `grainfall prepare`.
#[derive(Args, Debug)]
pub struct PrepareArgs {
    /// Scenario file, or paper:SA / paper:SS (default: from --material).
    scenario: Option<String>,
    /// The paper's sample of this material: aluminium (SA) or steel (SS).
    #[arg(long)]
    material: Option<String>,
    /// Sample file to write.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    common: Common,
}

/// `grainfall drop`.
#[derive(Args, Debug)]
pub struct DropArgs {
    /// Sample file from `grainfall prepare`.
    #[arg(long)]
    sample: PathBuf,
    /// Damping ratio of the drop (default: the sample's scenario).
    #[arg(long, allow_negative_numbers = true)]
    beta: Option<f64>,
    /// Drop height, mm (default: the sample's scenario).
    #[arg(long, allow_negative_numbers = true)]
    h0_mm: Option<f64>,
    /// Damping model of the drop (default: the sample's scenario, physics.damping).
    #[arg(long, value_parser = damping_models())]
    damping: Option<String>,
    /// Time step over the Rayleigh time (default: the sample's scenario).
    #[arg(long, allow_negative_numbers = true)]
    dt_fraction: Option<f64>,
    /// Largest --dt-fraction accepted (default 1): raise it only to test the instability
    /// detection.
    #[arg(long, allow_negative_numbers = true)]
    max_dt_fraction: Option<f64>,
    /// Adaptive time step bounded by this fraction of t_R (e.g. 0.5; default: the scenario's
    /// [timestep], fixed dt).
    #[arg(long, allow_negative_numbers = true)]
    adaptive_dt: Option<f64>,
    /// Test name for the summary.
    #[arg(long)]
    name: Option<String>,
    /// Run folder to write.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (0: automatic: one per 1000 spheres, at most one per core).
    #[arg(long, allow_negative_numbers = true, value_parser = parse_threads)]
    threads: Option<usize>,
    #[command(flatten)]
    checkpoint: CheckpointArgs,
}

/// `grainfall run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Scenario file, or a paper test by name: paper:TA3b ... paper:TS5h.
    scenario: String,
    /// Run folder to write (default: runs/NAME).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    common: Common,
}

/// `grainfall demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Run folder to write.
    #[arg(long, default_value = "runs/demo")]
    out: PathBuf,
    #[command(flatten)]
    common: Common,
}

/// Where and when checkpoints are written.
struct Checkpointer {
    path: PathBuf,
    command: String,
    scenario: Scenario,
    preparation: Option<PreparationReport>,
    every_steps: u64,
    every_wall: Option<Duration>,
    next_step: u64,
    last: Instant,
    /// Write one at the first resumable point (the start of each protocol).
    first: bool,
    stop: Arc<AtomicBool>,
    /// Step, size (bytes) and write time (s) of the last checkpoint written.
    last_written: Option<(u64, usize, f64)>,
}

impl Checkpointer {
    fn new(
        path: PathBuf,
        command: &str,
        sc: &Scenario,
        preparation: Option<PreparationReport>,
        stop: Arc<AtomicBool>,
    ) -> Checkpointer {
        let every = sc.checkpoint.every_wall_s;
        Checkpointer {
            path,
            command: command.into(),
            scenario: sc.clone(),
            preparation,
            every_steps: sc.checkpoint.every_steps,
            every_wall: (every > 0.0).then(|| Duration::from_secs_f64(every)),
            next_step: 0,
            last: Instant::now(),
            first: true,
            stop,
            last_written: None,
        }
    }

    fn due(&self, steps: u64) -> bool {
        self.first
            || self.stop.load(Ordering::Relaxed)
            || (self.every_steps > 0 && steps >= self.next_step)
            || self.every_wall.is_some_and(|d| self.last.elapsed() >= d)
    }
}

/// Progress bar, phase log, run-folder writer and checkpoint writer.
struct RunMonitor {
    bar: ProgressBar,
    phase: String,
    out: Option<PathBuf>,
    series: Option<BufWriter<File>>,
    /// What the run folder holds so far (saved in checkpoints).
    state: OutputState,
    root_l: f64,
    error: Option<anyhow::Error>,
    /// Off a terminal the bar is silent; a status line goes to the log every 30 s instead.
    log_every: Option<std::time::Duration>,
    last_log: std::time::Instant,
    checkpoints: Option<Checkpointer>,
}

impl RunMonitor {
    /// A monitor writing the run folder `out` (none: no folder), continuing from `restored`
    /// (series.csv is rewritten from its rows), with checkpoints by `checkpoints`.
    fn new(
        out: Option<PathBuf>,
        root_l: f64,
        restored: OutputState,
        checkpoints: Option<Checkpointer>,
    ) -> Result<RunMonitor> {
        let bar = ProgressBar::new(1);
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix:>20} [{bar:30}] {pos}/{len} steps, {per_sec}, ETA {eta} {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        let mut series = None;
        if let Some(dir) = &out {
            std::fs::create_dir_all(dir.join("vtk"))
                .with_context(|| format!("cannot create run folder {}", dir.display()))?;
            let path = dir.join("series.csv");
            let mut f = BufWriter::new(
                File::create(&path).with_context(|| format!("cannot create {}", path.display()))?,
            );
            writeln!(f, "{}", SeriesRow::HEADER)
                .with_context(|| format!("cannot write {}", path.display()))?;
            for row in &restored.series_rows {
                writeln!(f, "{}", row.csv())
                    .with_context(|| format!("cannot write {}", path.display()))?;
            }
            f.flush()
                .with_context(|| format!("cannot write {}", path.display()))?;
            series = Some(f);
        }
        Ok(RunMonitor {
            bar,
            phase: String::new(),
            out,
            series,
            state: restored,
            root_l,
            error: None,
            log_every: (!std::io::IsTerminal::is_terminal(&std::io::stderr()))
                .then(|| std::time::Duration::from_secs(30)),
            last_log: std::time::Instant::now(),
            checkpoints,
        })
    }

    fn keep(&mut self, r: Result<()>) {
        if let Err(e) = r {
            if self.error.is_none() {
                self.error = Some(e);
            }
        }
    }

    /// Flushes series.csv and returns the first write error kept so far.
    fn flush(&mut self) -> Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        if let Some(f) = self.series.as_mut() {
            f.flush().context("cannot write series.csv")?;
        }
        Ok(())
    }

    fn finish(mut self) -> Result<Vec<SeriesRow>> {
        self.bar.finish_and_clear();
        self.flush()?;
        self.series.take();
        if let Some(dir) = &self.out {
            self.state
                .pvd
                .write(&dir.join("vtk").join("particles.pvd"))?;
        }
        Ok(std::mem::take(&mut self.state.series_rows))
    }

    fn write_checkpoint<P: Checkpointed>(&mut self, point: ResumePoint<P>) -> Result<()> {
        self.flush()?;
        if let Some(dir) = &self.out {
            self.state
                .pvd
                .write(&dir.join("vtk").join("particles.pvd"))?;
        }
        let Some(cp) = self.checkpoints.as_mut() else {
            return Ok(());
        };
        let sim = point.sim;
        let t = Instant::now();
        let bytes = checkpoint::encode(
            &cp.command,
            &cp.scenario,
            cp.preparation.as_ref(),
            &self.state,
            point,
        )?;
        checkpoint::save_bytes(&cp.path, &bytes)?;
        let secs = t.elapsed().as_secs_f64();
        cp.last_written = Some((sim.steps, bytes.len(), secs));
        cp.first = false;
        cp.last = Instant::now();
        if let Some(k) = sim.steps.checked_div(cp.every_steps) {
            cp.next_step = (k + 1).saturating_mul(cp.every_steps);
        }
        if std::env::var_os("GRAINFALL_LOG_CHECKPOINTS").is_some() {
            self.bar.suspend(|| {
                eprintln!(
                    "checkpoint at step {}: {} bytes in {:.1} ms",
                    sim.steps,
                    bytes.len(),
                    1e3 * secs
                )
            });
        }
        if cp.stop.load(Ordering::Relaxed) {
            return Err(grainfall::Error::Interrupted {
                step: sim.steps,
                message: format!(
                    "checkpoint written to {}; continue with the same command and --resume",
                    cp.path.display()
                ),
            }
            .into());
        }
        Ok(())
    }
}

/// The protocols the run monitor serves, with their series rows.
trait Rows: Checkpointed {
    fn series(row: &Self::Row) -> Option<&SeriesRow>;
}
impl Rows for Preparation {
    fn series(_: &()) -> Option<&SeriesRow> {
        None
    }
}
impl Rows for DropTest {
    fn series(row: &SeriesRow) -> Option<&SeriesRow> {
        Some(row)
    }
}

impl<P: Rows> Monitor<P> for RunMonitor {
    fn progress(&mut self, p: &Progress, sim: &Simulation) {
        if p.phase != self.phase {
            self.phase = p.phase.to_string();
            self.bar.reset();
            self.bar.set_prefix(p.phase.to_string());
        }
        self.bar.set_length(p.max_steps);
        self.bar.set_position(p.steps);
        let rate = self.bar.per_sec();
        let msg = format!(
            "{rate:.0} steps/s, t = {:.3} s (real {:.4} s), ratio {:.3e}",
            sim.time,
            sim.time / self.root_l,
            p.ratio
        );
        if let Some(every) = self.log_every {
            if self.last_log.elapsed() >= every {
                self.last_log = std::time::Instant::now();
                eprintln!(
                    "  {}: {} of at most {} steps, {msg}",
                    p.phase, p.steps, p.max_steps
                );
            }
        }
        self.bar.set_message(msg);
    }

    fn phase_done(&mut self, r: &PhaseReport) {
        let stress = |s: Option<f64>| s.map(kpa).unwrap_or_else(|| "-".into());
        self.bar.suspend(|| {
            eprintln!(
                "phase {:<20} {:>8} steps {:>8.1} s wall  ratio {:.2e}{}  top {}  floor {} ({})  packing {:.3}  coordination {:.2}",
                r.name,
                r.steps,
                r.wall_clock_s,
                r.ratio,
                if r.reached { "" } else { " (step limit hit)" },
                stress(r.top_stress_kpa),
                stress(r.floor_stress_kpa),
                if r.weight_stress_kpa.abs() < 5e-4 {
                    "no gravity yet".to_string()
                } else {
                    format!("weight {}", kpa(r.weight_stress_kpa))
                },
                r.packing_fraction,
                r.coordination
            )
        });
    }

    fn snapshot(&mut self, label: &str, sim: &Simulation) {
        let Some(dir) = self.out.clone() else { return };
        if label == "start" {
            self.state.t0_s = sim.time;
        }
        let name = format!("particles_{:04}_{label}.vtp", self.state.snapshots);
        self.state.snapshots += 1;
        let r = write_vtp(&dir.join("vtk").join(&name), sim).map_err(|e| anyhow!("{e}"));
        // Times in the index are real-equivalent seconds since the release, as in series.csv.
        self.state
            .pvd
            .push((sim.time - self.state.t0_s) / self.root_l, name);
        self.keep(r);
        if label == "first_contact" {
            let r = write_vtp(&dir.join("vtk").join("first_contact.vtp"), sim)
                .map_err(|e| anyhow!("{e}"));
            self.keep(r);
            let mut s = String::from("id,x_m,y_m,z_m,radius_m\n");
            let p = &sim.particles;
            for i in 0..p.len() {
                let q = p.pos(i);
                s += &format!(
                    "{},{:.9e},{:.9e},{:.9e},{:.9e}\n",
                    p.id[i], q.x, q.y, q.z, p.radius[i]
                );
            }
            let r = write_atomic(&dir.join("first_contact.csv"), s.as_bytes())
                .map_err(|e| anyhow!("{e}"));
            self.keep(r);
        }
    }

    fn series_row(&mut self, row: &P::Row) {
        let Some(row) = P::series(row) else { return };
        // The guard runs before every row; this is the last line of defence for the file.
        if row.csv().contains("NaN") {
            self.keep(Err(anyhow!(
                "refusing to write a NaN into series.csv at t = {} s",
                row.t_s
            )));
            return;
        }
        if let Some(f) = self.series.as_mut() {
            let r = writeln!(f, "{}", row.csv()).context("cannot write series.csv");
            self.keep(r);
        }
        self.state.series_rows.push(*row);
    }

    fn checkpoint_due(&mut self, steps: u64) -> bool {
        self.checkpoints.as_ref().is_some_and(|c| c.due(steps))
    }

    fn checkpoint(&mut self, point: ResumePoint<P>) -> grainfall::Result<()> {
        self.write_checkpoint(point)
            .map_err(|e| match e.downcast::<grainfall::Error>() {
                Ok(e) => e,
                Err(e) => grainfall::Error::Other(format!("{e:#}")),
            })
    }
}

/// A stress in kPa with three decimals, never `-0.000`.
fn kpa(v: f64) -> String {
    let v = if v.abs() < 5e-4 { 0.0 } else { v };
    format!("{v:.3} kPa")
}

fn print_preparation(rep: &PreparationReport, sc: &Scenario) {
    let (p1, p2) = match sc.material.base.as_str() {
        "steel" => (0.625, 0.447),
        _ => (0.302, 0.215),
    };
    eprintln!(
        "prepared in {:.0} s: height {:.1} mm, packing {:.3}; floor {} against the weight {} ({:.1}%)",
        rep.wall_clock_s,
        rep.height_mm,
        rep.packing_fraction,
        kpa(rep.floor_stress_kpa),
        kpa(rep.weight_stress_kpa),
        100.0 * rep.floor_stress_kpa / rep.weight_stress_kpa
    );
    let how = match sc.preparation.top_stress_kpa {
        Some(t) => format!(
            "the top wall pressed to {t} kPa and held it, then the packing relaxed under the stopped wall; the paper reports {p1} and {p2} kPa, which these samples are not expected to keep (README: where the preparation departs from the paper)"
        ),
        None => format!(
            "the top wall stayed at the prism height; the paper reports {p1} and {p2} kPa"
        ),
    };
    eprintln!(
        "  top-wall stress after phase 1 {}, after phase 2 {}: {how}",
        kpa(rep.top_stress_phase1_kpa),
        kpa(rep.top_stress_phase2_kpa)
    );
}

/// Name of the checkpoint file in a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// The flag set by SIGINT and SIGTERM: the run writes a checkpoint at its next resumable
/// point and stops. A second signal ends the process at once.
fn stop_flag() -> Result<Arc<AtomicBool>> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    if let Some(f) = FLAG.get() {
        return Ok(Arc::clone(f));
    }
    let f = Arc::new(AtomicBool::new(false));
    for (sig, code) in [
        (signal_hook::consts::SIGINT, 130),
        (signal_hook::consts::SIGTERM, 143),
    ] {
        signal_hook::flag::register_conditional_shutdown(sig, code, Arc::clone(&f))
            .context("cannot install the signal handler")?;
        signal_hook::flag::register(sig, Arc::clone(&f))
            .context("cannot install the signal handler")?;
    }
    Ok(Arc::clone(FLAG.get_or_init(|| f)))
}

/// Checks that folder `dir` can be created and written, before any work starts.
fn probe_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))?;
    let probe = dir.join(".grainfall-write-test");
    write_atomic(&probe, b"ok")
        .map_err(|e| anyhow!("output folder {} is not writable: {e}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Removes the temporary files a killed run may have left in `dir` and `dir/vtk` (names
/// `.NAME.PID-K-NS.tmp.EXT`, see `grainfall::io::temp_path_for`); with `only`, just those of
/// the files named there (and nothing in `dir/vtk`).
fn remove_stale_temps(dir: &Path, only: Option<&[String]>) {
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
enum StartPoint {
    /// From the beginning.
    Fresh,
    /// From a checkpoint.
    Resume(Box<Checkpoint>),
    /// Nothing to do: the run finished.
    Finished,
}

/// Decides where a command starts: `cp_path` is its checkpoint, `done` a file that exists
/// once it has finished.
fn start_point(
    cp_path: &Path,
    done: &Path,
    resume: bool,
    command: &str,
    sc: &Scenario,
) -> Result<StartPoint> {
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
            bail!(
                "{} holds the checkpoint of an interrupted run: add --resume to continue it, or delete it to start over",
                cp_path.display()
            );
        }
        return Ok(StartPoint::Fresh);
    }
    if !exists {
        if done.exists() {
            eprintln!(
                "{} exists and there is no checkpoint: the run finished, nothing to resume",
                done.display()
            );
            return Ok(StartPoint::Finished);
        }
        eprintln!(
            "no checkpoint at {}: starting from the beginning",
            cp_path.display()
        );
        return Ok(StartPoint::Fresh);
    }
    let cp = Checkpoint::load(cp_path)?;
    cp.check_resumable(command, sc, &cp_path.display().to_string())?;
    eprintln!(
        "resuming from {} at step {}",
        cp_path.display(),
        cp.sim.steps
    );
    Ok(StartPoint::Resume(Box::new(cp)))
}

/// A protocol's error, with where the last good checkpoint is when the run became unstable.
fn explain(e: grainfall::Error, mon: &RunMonitor) -> anyhow::Error {
    let hint = match (&e, mon.checkpoints.as_ref()) {
        (grainfall::Error::Unstable { .. }, Some(cp)) => match cp.last_written {
            Some((step, _, _)) => format!(
                "\nthe last good checkpoint (step {step}) is kept at {}",
                cp.path.display()
            ),
            None => String::new(),
        },
        _ => String::new(),
    };
    if hint.is_empty() {
        anyhow::Error::new(e)
    } else {
        anyhow!("{e}{hint}")
    }
}

/// Removes a finished run's checkpoint.
fn remove_checkpoint(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(anyhow!("cannot remove {}: {e}", path.display())),
    }
}

/// Prepares the sample of `sc` (from its start, or from `from`), checkpointing to `cp_path`.
fn prepare_sample(
    command: &str,
    sc: &Scenario,
    cp_path: &Path,
    from: Option<(Simulation, PrepareState)>,
) -> Result<Sample> {
    let cps = Checkpointer::new(cp_path.to_path_buf(), command, sc, None, stop_flag()?);
    let mut mon = RunMonitor::new(
        None,
        sc.physics.mass_scaling.sqrt(),
        OutputState::default(),
        Some(cps),
    )?;
    let settings = sc.preparation_settings()?;
    let (sim, st) = match from {
        Some(x) => x,
        None => start_prepare(&settings)?,
    };
    let (sim, rep) =
        continue_prepare(sim, st, &settings, &mut mon).map_err(|e| explain(e, &mon))?;
    mon.finish()?;
    print_preparation(&rep, sc);
    Ok(Sample {
        program_version: env!("CARGO_PKG_VERSION").to_string(),
        scenario: sc.clone(),
        preparation: rep,
        sim,
    })
}

/// Where a drop starts.
enum DropStart {
    /// From a prepared sample's state.
    Sample(Box<Simulation>),
    /// From a checkpoint inside the drop.
    Resume(Box<(Simulation, DropState, OutputState)>),
}

/// Runs a drop with scenario `sc`, writing the run folder `out` (checkpoints included).
fn run_drop(
    command: &str,
    preparation: &PreparationReport,
    from: DropStart,
    sc: &Scenario,
    out: &Path,
) -> Result<DropResult> {
    let cp_path = out.join(CHECKPOINT_FILE);
    let cps = Checkpointer::new(
        cp_path.clone(),
        command,
        sc,
        Some(preparation.clone()),
        stop_flag()?,
    );
    let (start, restored) = match from {
        DropStart::Sample(sim) => (Err(*sim), OutputState::default()),
        DropStart::Resume(b) => {
            let (sim, st, output) = *b;
            (Ok((sim, st)), output)
        }
    };
    let mut mon = RunMonitor::new(
        Some(out.to_path_buf()),
        sc.physics.mass_scaling.sqrt(),
        restored,
        Some(cps),
    )?;
    let settings = sc.drop_settings()?;
    let (sim, st) = match start {
        Ok(x) => x,
        Err(sim) => start_drop(sim, &settings, &mut mon).map_err(|e| explain(e, &mon))?,
    };
    let (sim, result) =
        continue_drop(sim, st, &settings, &mut mon).map_err(|e| explain(e, &mon))?;
    let rows = mon.finish()?;
    let summary = serde_json::json!({
        "test": result.test,
        "material": result.material,
        "damping": result.damping,
        "beta": result.beta,
        "h0_mm": result.h0_mm,
        "particles": result.particles,
        "h_f_mm": result.h_f_mm,
        "h_f_surface_mm": result.h_f_surface_mm,
        "packing_fraction": result.packing_fraction,
        "packing_fraction_interior": result.packing_fraction_interior,
        "steps": result.steps,
        "dt_s": result.dt_s,
        "dt_over_rayleigh": result.dt_over_rayleigh,
        "adaptive_dt": result.adaptive_dt,
        "dt_range_s": [result.dt_min_s, result.dt_max_s],
        "sim_time_s": result.sim_time_s,
        "real_time_s": result.real_time_s,
        "first_floor_contact_s": result.first_floor_contact_s,
        "first_floor_contact_real_s": result.first_floor_contact_real_s,
        "max_kinetic_j": result.max_kinetic_j,
        "potential_at_first_contact_j": result.potential_at_first_contact_j,
        "kinetic_at_first_contact_j": result.kinetic_at_first_contact_j,
        "final_ratio": result.final_ratio,
        "reached_target": result.reached_target,
        "seed": sc.particles.seed,
        "hit_max_time": result.hit_max_time,
        "wall_clock_s": result.wall_clock_s,
        "state_hash": format!("{:016x}", state_hash(&sim)),
        "preparation": preparation,
        "grainfall_version": env!("CARGO_PKG_VERSION"),
    });
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    if sc.output.plots {
        draw_plots(&sim, sc, &result, &rows, out)?;
    }
    remove_checkpoint(&cp_path)?;
    eprintln!(
        "{}: h_f = {:.2} mm (surface rule {:.2} mm), packing {:.4} (interior {}), first floor contact at {} s real, {} steps, {:.0} s{}",
        result.test,
        result.h_f_mm,
        result.h_f_surface_mm,
        result.packing_fraction,
        result.packing_fraction_interior.map(|v| format!("{v:.4}")).unwrap_or_else(|| "-".into()),
        result.first_floor_contact_real_s.map(|v| format!("{v:.4}")).unwrap_or_else(|| "-".into()),
        result.steps,
        result.wall_clock_s,
        if result.hit_max_time { " (time limit hit before equilibrium)" } else { "" }
    );
    eprintln!(
        "wrote {}/ (summary.json, series.csv, vtk/particles.pvd, plots)",
        out.display()
    );
    Ok(result)
}

/// `run` and `demo`: prepares the sample of `sc` into `out/sample.sample` and drops it,
/// checkpointing to `out/checkpoint.bin` throughout.
fn prepare_and_drop(command: &str, sc: &Scenario, out: &Path, resume: bool) -> Result<()> {
    probe_dir(out)?;
    let cp_path = out.join(CHECKPOINT_FILE);
    let from = match start_point(&cp_path, &out.join("summary.json"), resume, command, sc)? {
        StartPoint::Finished => return Ok(()),
        StartPoint::Fresh => None,
        StartPoint::Resume(cp) => Some(*cp),
    };
    let (preparation, start) = match from {
        Some(Checkpoint {
            stage: Stage::Drop(st),
            sim,
            preparation: Some(prep),
            output,
            ..
        }) => (prep, DropStart::Resume(Box::new((sim, st, output)))),
        Some(Checkpoint {
            stage: Stage::Drop(_),
            ..
        }) => bail!(
            "{}: a drop checkpoint without its preparation report",
            cp_path.display()
        ),
        Some(Checkpoint {
            stage: Stage::Prepare(st),
            sim,
            ..
        }) => {
            let sample = prepare_sample(command, sc, &cp_path, Some((sim, st)))?;
            sample.save(&out.join("sample.sample"))?;
            (sample.preparation, DropStart::Sample(Box::new(sample.sim)))
        }
        None => {
            let sample = prepare_sample(command, sc, &cp_path, None)?;
            sample.save(&out.join("sample.sample"))?;
            (sample.preparation, DropStart::Sample(Box::new(sample.sim)))
        }
    };
    run_drop(command, &preparation, start, sc, out)?;
    Ok(())
}

/// Draws `plot` to `stem` (.png and .svg).
fn save_plot(plot: &Plot, stem: &Path) -> Result<()> {
    plot::save(plot, stem).map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// The run folder's plots: `energies` (every energy term of series.csv, the first floor
/// contact marked), `coordination` (from the prepared state at the release) and `profile` (the
/// top layer with h_f by both rules).
fn draw_plots(
    sim: &Simulation,
    sc: &Scenario,
    result: &DropResult,
    rows: &[SeriesRow],
    out: &Path,
) -> Result<()> {
    let col = |f: fn(&SeriesRow) -> f64, label: &str| Series {
        label: label.into(),
        points: rows.iter().map(|r| (r.t_real_s, f(r))).collect(),
    };
    let time = "real-equivalent time since release (s)";
    let contact: Vec<RefLine> = result
        .first_floor_contact_real_s
        .map(|t| RefLine {
            label: format!("first floor contact, t = {t:.4} s"),
            vertical: true,
            at: t,
        })
        .into_iter()
        .collect();
    let energies = [
        col(|r| r.potential_j, "potential"),
        col(|r| r.kinetic_j, "kinetic (translation)"),
        col(|r| r.rotational_j, "kinetic (rotation)"),
        col(|r| r.total_j, "total = potential + kinetic"),
        col(|r| r.elastic_j, "elastic (contact springs)"),
        col(|r| r.damping_j, "dissipated by damping"),
        col(|r| r.friction_j, "dissipated by friction"),
    ];
    // The paper's damping acts on the absolute velocity of every sphere that touches another,
    // so a sample falling as a packed body loses energy before it meets the floor.
    let mut note = String::new();
    if let (Some(t), Some(first)) = (result.first_floor_contact_real_s, rows.first()) {
        let before = rows.iter().take_while(|r| r.t_real_s <= t).last();
        if let Some(b) = before.filter(|_| first.total_j > 0.0) {
            let loss = (first.total_j - b.total_j) / first.total_j;
            if loss > 1e-3 {
                let why = if sc.physics.damping.starts_with("paper")
                    || sc.physics.damping.starts_with("mass")
                {
                    "the paper's damping acts on the absolute velocity of every sphere that touches another, and in free fall the spheres still touch one another"
                } else {
                    "damping and friction act in the contacts the falling spheres still have"
                };
                note = format!(
                    "Free fall (release to first floor contact): the total energy loses {:.1}% of its value at the release before any impact, {:.1} points of it to damping: {why}.",
                    100.0 * loss,
                    100.0 * b.damping_j / first.total_j
                );
            }
        }
    }
    save_plot(
        &Plot {
            title: &format!(
                "{}: energies after the release ({} damping, beta {}, h0 {} mm)",
                sc.name, sc.physics.damping, sc.physics.beta, sc.drop.h0_mm
            ),
            x_label: time,
            y_label: "energy (J)",
            series: &energies,
            style: Style::Line,
            lines: &contact,
            note: &note,
            ..Default::default()
        },
        &out.join("energies"),
    )?;
    let coord = [
        col(|r| r.coordination, "sphere-sphere contacts"),
        col(|r| r.wall_coordination, "sphere-wall contacts"),
    ];
    let note = match rows.first() {
        Some(r) if r.t_real_s == 0.0 => format!(
            "t = 0 is the prepared sample at its release: {:.2} sphere-sphere contacts per sphere (the support no longer counts among the walls).",
            r.coordination
        ),
        _ => String::new(),
    };
    save_plot(
        &Plot {
            title: &format!("{}: coordination number after the release", sc.name),
            x_label: time,
            y_label: "contacts per sphere",
            series: &coord,
            style: Style::Line,
            lines: &contact,
            note: &note,
            ..Default::default()
        },
        &out.join("coordination"),
    )?;
    let (w, d) = (sc.container.width_mm * 1e-3, sc.container.depth_mm * 1e-3);
    let diameter = 2.0 * sc.particles.radius_mm * 1e-3;
    let hr = measure_height(sim, [0.0, w, 0.0, d], 0.0, diameter);
    let top = [Series {
        label: format!(
            "top of the highest sphere of each column ({})",
            hr.top_layer.len()
        ),
        points: hr
            .top_layer
            .iter()
            .map(|t| (t.0 * 1e3, t.2 * 1e3))
            .collect(),
    }];
    let heights = [
        RefLine {
            label: format!("h_f, column rule: {:.2} mm", hr.h_f * 1e3),
            vertical: false,
            at: hr.h_f * 1e3,
        },
        RefLine {
            label: format!("h_f, surface rule: {:.2} mm", hr.h_f_surface * 1e3),
            vertical: false,
            at: hr.h_f_surface * 1e3,
        },
    ];
    let note = format!(
        "Column rule: the {:.0} x {:.0} mm floor is divided into square columns one sphere diameter ({:.1} mm) wide; the sphere with the highest top in each column is in the top layer (dots), and h_f is the mean height of their tops above the floor. Surface rule: (highest + lowest top-layer top) / 2, as the experiments measured. Spheres of all depths y are drawn against x.",
        sc.container.width_mm,
        sc.container.depth_mm,
        diameter * 1e3
    );
    save_plot(
        &Plot {
            title: &format!(
                "{}: top layer after the drop, and h_f by both rules",
                sc.name
            ),
            x_label: "x (mm)",
            y_label: "height of the sphere top above the floor, z + r (mm)",
            series: &top,
            style: Style::Points,
            lines: &heights,
            note: &note,
            ..Default::default()
        },
        &out.join("profile"),
    )
}

/// `grainfall prepare`.
pub fn prepare_cmd(a: PrepareArgs) -> Result<()> {
    let spec = match (&a.scenario, &a.material) {
        (Some(s), None) => s.clone(),
        (None, Some(m)) => match m.as_str() {
            "aluminium" | "aluminum" => "paper:SA".to_string(),
            "steel" => "paper:SS".to_string(),
            other => bail!("--material {other}: unknown material (allowed: aluminium, steel)"),
        },
        (None, None) => "paper:SA".to_string(),
        (Some(_), Some(_)) => bail!("give a scenario or --material, not both"),
    };
    let mut sc = load_scenario(&spec)?;
    a.common.apply(&mut sc)?;
    if a.out.is_dir() {
        bail!(
            "--out {}: is a folder; give the sample file to write",
            a.out.display()
        );
    }
    let dir = match a.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    probe_dir(&dir)?;
    let mut cp_name = a.out.clone().into_os_string();
    cp_name.push(".checkpoint");
    let cp_path = PathBuf::from(cp_name);
    let from = match start_point(&cp_path, &a.out, a.common.checkpoint.resume, "prepare", &sc)? {
        StartPoint::Finished => return Ok(()),
        StartPoint::Fresh => None,
        StartPoint::Resume(cp) => match cp.stage {
            Stage::Prepare(st) => Some((cp.sim, st)),
            Stage::Drop(_) => bail!("{}: not a preparation checkpoint", cp_path.display()),
        },
    };
    let sample = prepare_sample("prepare", &sc, &cp_path, from)?;
    sample.save(&a.out)?;
    remove_checkpoint(&cp_path)?;
    eprintln!("wrote sample {}", a.out.display());
    Ok(())
}

/// `grainfall drop`.
pub fn drop_cmd(a: DropArgs) -> Result<()> {
    let sample = Sample::load(&a.sample)?;
    let mut sc = sample.scenario.clone();
    if let Some(b) = a.beta {
        sc.physics.beta = b;
    }
    if let Some(h) = a.h0_mm {
        sc.drop.h0_mm = h;
    }
    if let Some(d) = a.damping {
        sc.physics.damping = d;
    }
    if let Some(t) = a.threads {
        sc.physics.threads = t;
    }
    if let Some(f) = a.dt_fraction {
        sc.physics.dt_fraction = f;
    }
    if let Some(f) = a.max_dt_fraction {
        sc.checks.max_dt_fraction = f;
    }
    if let Some(f) = a.adaptive_dt {
        sc.timestep.adaptive = true;
        sc.timestep.max_fraction = f;
    }
    a.checkpoint.apply(&mut sc);
    sc.name = a
        .name
        .unwrap_or_else(|| format!("{}-beta{}-h{}", sc.name, sc.physics.beta, sc.drop.h0_mm));
    sc.validate()?;
    probe_dir(&a.out)?;
    let cp_path = a.out.join(CHECKPOINT_FILE);
    let start = match start_point(
        &cp_path,
        &a.out.join("summary.json"),
        a.checkpoint.resume,
        "drop",
        &sc,
    )? {
        StartPoint::Finished => return Ok(()),
        StartPoint::Fresh => DropStart::Sample(Box::new(sample.sim)),
        StartPoint::Resume(cp) => match cp.stage {
            Stage::Drop(st) => DropStart::Resume(Box::new((cp.sim, st, cp.output))),
            Stage::Prepare(_) => bail!("{}: not a drop checkpoint", cp_path.display()),
        },
    };
    run_drop("drop", &sample.preparation, start, &sc, &a.out)?;
    Ok(())
}

/// `grainfall run`.
pub fn run_cmd(a: RunArgs) -> Result<()> {
    let mut sc = load_scenario(&a.scenario)?;
    a.common.apply(&mut sc)?;
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(&sc.name));
    prepare_and_drop("run", &sc, &out, a.common.checkpoint.resume)
}

/// `grainfall demo`.
pub fn demo_cmd(a: DemoArgs) -> Result<()> {
    let mut sc = demo_scenario();
    a.common.apply(&mut sc)?;
    eprintln!(
        "demo: {} aluminium spheres in a {} x {} mm prism, dropped from {} mm with the paper's damping (beta {})",
        sc.particles.count, sc.container.width_mm, sc.container.depth_mm, sc.drop.h0_mm, sc.physics.beta
    );
    let started = std::time::Instant::now();
    prepare_and_drop("demo", &sc, &a.out, a.common.checkpoint.resume)?;
    eprintln!("demo done in {:.0} s: open {}/vtk/particles.pvd in ParaView, see {}/summary.json and the PNG plots", started.elapsed().as_secs_f64(), a.out.display(), a.out.display());
    Ok(())
}
