//! `grainfall prepare`, `drop`, `run` and `demo`: the drop-test study from the command line.

use super::progress::{print_preparation, ProgressLog};
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use grainfall::io::checkpoint::{Checkpoint, Checkpointed, OutputState, Stage};
use grainfall::io::monitors::checkpoints::{
    self, probe_dir, start_point, Checkpoints, Policy, StartPoint, CHECKPOINT_FILE,
};
use grainfall::io::monitors::first_contact::FirstContact;
use grainfall::io::monitors::plots::Plots;
use grainfall::io::monitors::series::SeriesCsv;
use grainfall::io::monitors::summary::Summary;
use grainfall::io::monitors::vtk::VtkSnapshots;
use grainfall::io::monitors::Monitors;
use grainfall::io::sample::Sample;
use grainfall::io::scenario::{paper, Scenario};
use grainfall::protocol::drop::{continue_drop, start_drop, DropResult, DropState, DropTest};
use grainfall::protocol::prepare::{
    continue_prepare, start_prepare, Preparation, PreparationReport, PrepareState,
};
use grainfall::Simulation;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Where a scenario comes from: a file, or `paper:SA`, `paper:SS`, `paper:TA3b`, ...
pub fn load_scenario(spec: &str) -> Result<Scenario> {
    if spec.starts_with("paper:") {
        return paper::preset(spec).map_err(|e| anyhow!(e));
    }
    Ok(Scenario::from_file(Path::new(spec))?)
}

/// The built-in demo (see [`paper::demo`]).
pub fn demo_scenario() -> Scenario {
    paper::demo()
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

/// One time of `--snapshot-at-real-s`: a finite number of seconds, at least 0.
fn parse_time(s: &str) -> std::result::Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        _ => Err(format!(
            "'{s}' is not a time (allowed: real-equivalent seconds since the release, >= 0, e.g. 0,0.126,0.21)"
        )),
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
    clap::builder::PossibleValuesParser::new(
        grainfall::contact::damping::DAMPING_MODELS
            .iter()
            .map(|&(name, aliases, help)| {
                PossibleValue::new(name)
                    .aliases(aliases.iter().copied())
                    .help(help)
            }),
    )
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
    /// Settle under gravity by the ramp (preparation.settle_gravity_factor): collapse at K
    /// times gravity, then lower it to the scenario's over 9000 quenched steps and hold (1 to
    /// 10000). For a full-size SA, 300 takes about half the direct settle's steps and time
    /// (0.9 of a TA3b drop's time against 2.0 on two threads) and gives its samples within their
    /// scatter between seeds; 1000 (real gravity for the paper's mass scaling) about 40%, 0.2-0.7
    /// mm taller (docs/performance.md).
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    settle_gravity_factor: Option<f64>,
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
    /// Sphere friction coefficient of the drop (>= 0; default: the sample's scenario,
    /// material.friction). The sample is reused as prepared (its preparation friction is
    /// material.friction_preparation), so one sample serves every friction.
    #[arg(long, allow_negative_numbers = true)]
    friction: Option<f64>,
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
    contact: super::contact::ContactArgs,
    #[command(flatten)]
    snapshots: SnapshotArgs,
    #[command(flatten)]
    checkpoint: CheckpointArgs,
}

/// Snapshot options of `drop` and `run`.
#[derive(Args, Debug, Clone)]
pub struct SnapshotArgs {
    /// Also write VTK snapshots at these real-equivalent times since the release, s,
    /// comma-separated (output.snapshot_times_real_s; e.g. the paper's Fig. 9:
    /// 0,0.126,0.210,0.269,0.295,0.320,0.379,0.463,0.632,0.800). Each is the first state at or
    /// after the time where the drop stops for its checks (at most checks.every_steps steps
    /// later).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, value_parser = parse_time)]
    snapshot_at_real_s: Option<Vec<f64>>,
}

impl SnapshotArgs {
    fn apply(&self, sc: &mut Scenario) {
        if let Some(t) = &self.snapshot_at_real_s {
            sc.output.snapshot_times_real_s = t.clone();
        }
    }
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
    snapshots: SnapshotArgs,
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

/// The flag set by SIGINT and SIGTERM: the run writes a checkpoint at its next resumable
/// point and stops. A second signal ends the process at once.
fn stop_flag() -> Result<Arc<AtomicBool>> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    if let Some(f) = FLAG.get() {
        return Ok(Arc::clone(f));
    }
    let f = signal_flag()?;
    Ok(Arc::clone(FLAG.get_or_init(|| f)))
}

/// A new flag that SIGINT and SIGTERM set; a second signal ends the process at once (exit
/// status 130 or 143, as a shell reports a process ended by the signal).
pub(super) fn signal_flag() -> Result<Arc<AtomicBool>> {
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
    Ok(f)
}

/// A protocol's error, with where the last good checkpoint is when the run became unstable.
fn explain<P: Checkpointed>(e: grainfall::Error, mon: &Checkpoints<P>) -> anyhow::Error {
    let hint = match (&e, mon.last_written()) {
        (grainfall::Error::Unstable { .. }, Some((step, _, _))) => format!(
            "\nthe last good checkpoint (step {step}) is kept at {}",
            mon.path().display()
        ),
        _ => String::new(),
    };
    if hint.is_empty() {
        anyhow::Error::new(e)
    } else {
        anyhow!("{e}{hint}")
    }
}

/// Whether to log every checkpoint written (`GRAINFALL_LOG_CHECKPOINTS` set).
fn log_checkpoints() -> bool {
    std::env::var_os("GRAINFALL_LOG_CHECKPOINTS").is_some()
}

/// Decides where a command starts (see [`start_point`]), printing why.
fn start_at(
    cp_path: &Path,
    done: &Path,
    resume: bool,
    command: &str,
    sc: &Scenario,
) -> Result<StartPoint> {
    let (start, why) = start_point(cp_path, done, resume, command, sc)?;
    if let Some(why) = why {
        eprintln!("{why}");
    }
    Ok(start)
}

/// Prepares the sample of `sc` (from its start, or from `from`), checkpointing to `cp_path`.
fn prepare_sample(
    command: &str,
    sc: &Scenario,
    cp_path: &Path,
    from: Option<(Simulation, PrepareState)>,
) -> Result<Sample> {
    let settings = sc.preparation_settings()?;
    let outputs = Monitors::new().with(ProgressLog::new(sc.physics.mass_scaling.sqrt()));
    let policy = Policy::of(sc, stop_flag()?);
    let mut mon = Checkpoints::<Preparation>::new(cp_path, command, sc, None, policy, outputs)
        .logged(log_checkpoints());
    let (sim, st) = match from {
        Some(x) => x,
        None => start_prepare(&settings)?,
    };
    let (sim, rep) =
        continue_prepare(sim, st, &settings, &mut mon).map_err(|e| explain(e, &mon))?;
    print_preparation(&rep, &sc.material.base, sc.preparation.top_stress_kpa);
    if let Some(t) = sc.extended_table()?.filter(|t| !t.components.is_empty()) {
        let ps = &sim.particles;
        let mut drawn: Vec<(u32, f64, u16)> = (0..ps.len())
            .map(|i| (ps.id[i], 2.0 * ps.radius[i], ps.material[i]))
            .collect();
        drawn.sort_by_key(|x| x.0);
        let drawn: Vec<(f64, u16)> = drawn.into_iter().map(|x| (x.1, x.2)).collect();
        let g = grainfall::psd::GradingReport::of(&t.components, &drawn, &t.names());
        let [a, b, c] = g.requested_d10_d50_d90_mm;
        let [x, y, z] = g.drawn_d10_d50_d90_mm;
        eprintln!(
            "  grading by mass: d10 / d50 / d90 drawn {x:.3} / {y:.3} / {z:.3} mm, requested {a:.3} / {b:.3} / {c:.3} mm"
        );
        for k in &g.classes {
            eprintln!(
                "    {} {:.3}-{:.3} mm: {} spheres, mass fraction {:.4} (requested {:.4})",
                k.material,
                k.d_min_mm,
                k.d_max_mm,
                k.count,
                k.mass_fraction_drawn,
                k.mass_fraction_requested
            );
        }
    }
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
    let settings = sc.drop_settings()?;
    let cp_path = out.join(CHECKPOINT_FILE);
    let (start, restored) = match from {
        DropStart::Sample(sim) => (Err(*sim), OutputState::default()),
        DropStart::Resume(b) => {
            let (sim, st, output) = *b;
            (Ok((sim, st)), output)
        }
    };
    // The run folder's files, one monitor each, inside the checkpoint writer that saves their
    // state.
    let root_l = sc.physics.mass_scaling.sqrt();
    let mut outputs = Monitors::new()
        .with(ProgressLog::new(root_l))
        .with(
            VtkSnapshots::create(out, &restored, root_l)?
                .at_real_times(&sc.output.snapshot_times_real_s),
        )
        .with(SeriesCsv::create(out, &restored)?)
        .with(FirstContact::new(out))
        .with(Summary::new(out, sc.particles.seed, preparation.clone()));
    if sc.output.plots {
        outputs.push(Plots::new(out, &settings, &restored));
    }
    let policy = Policy::of(sc, stop_flag()?);
    let prep = Some(preparation.clone());
    let mut mon = Checkpoints::<DropTest>::new(&cp_path, command, sc, prep, policy, outputs)
        .logged(log_checkpoints());
    let (sim, st) = match start {
        Ok(x) => x,
        Err(sim) => start_drop(sim, &settings, &mut mon).map_err(|e| explain(e, &mon))?,
    };
    let (_, result) = continue_drop(sim, st, &settings, &mut mon).map_err(|e| explain(e, &mon))?;
    checkpoints::remove(&cp_path)?;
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
    let from = match start_at(&cp_path, &out.join("summary.json"), resume, command, sc)? {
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
    if let Some(k) = a.settle_gravity_factor {
        if !(k.is_finite() && (1.0..=1e4).contains(&k)) {
            bail!("--settle-gravity-factor {k}: out of range (allowed: 1 to 10000)");
        }
        sc.preparation.settle_gravity_factor = k;
    }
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
    let from = match start_at(&cp_path, &a.out, a.common.checkpoint.resume, "prepare", &sc)? {
        StartPoint::Finished => return Ok(()),
        StartPoint::Fresh => None,
        StartPoint::Resume(cp) => match cp.stage {
            Stage::Prepare(st) => Some((cp.sim, st)),
            Stage::Drop(_) => bail!("{}: not a preparation checkpoint", cp_path.display()),
        },
    };
    let sample = prepare_sample("prepare", &sc, &cp_path, from)?;
    sample.save(&a.out)?;
    checkpoints::remove(&cp_path)?;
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
    if let Some(mu) = a.friction {
        sc.material.friction = Some(mu);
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
    a.contact.apply(&mut sc);
    a.checkpoint.apply(&mut sc);
    a.snapshots.apply(&mut sc);
    sc.name = a
        .name
        .unwrap_or_else(|| format!("{}-beta{}-h{}", sc.name, sc.physics.beta, sc.drop.h0_mm));
    sc.validate()?;
    probe_dir(&a.out)?;
    let cp_path = a.out.join(CHECKPOINT_FILE);
    let start = match start_at(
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
    a.snapshots.apply(&mut sc);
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
