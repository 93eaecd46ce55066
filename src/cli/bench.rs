//! `grainfall bench`: throughput in particle-steps per second on named scenes.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use grainfall::contact::{ContactModel, DampingModel};
use grainfall::io::sample::Sample;
use grainfall::io::scenario::Scenario;
use grainfall::observe::{coordination, state_hash, unbalanced_force_ratio};
use grainfall::pipeline::{ListHints, Pipelining, RecordRing, SimdPath};
use grainfall::protocol::pile::{
    compressed_lattice, ramp_gravity, run_quenched, LatticeFill, RAMP_CHUNKS, RAMP_CHUNK_STEPS,
};
use grainfall::protocol::prepare::PreparationReport;
use grainfall::{Material, Simulation, Vec3};
use std::path::PathBuf;
use std::time::Instant;

/// The pair kernel's software pipelining, as `--pipeline` spells it.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum PipelineArg {
    /// On for the paper's law, except on AMD Zen and Zen+; off for a contact dashpot and the
    /// contact options (`Pipelining::best_for`).
    Auto,
    /// The next block's geometry issued before this block's law.
    On,
    /// One block at a time.
    Off,
}

/// Keeps every CPU busy for `ms` milliseconds (see `--warm-up-ms`).
fn warm_up(ms: u64) {
    if ms == 0 {
        return;
    }
    let until = Instant::now() + std::time::Duration::from_millis(ms);
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..cpus {
            s.spawn(|| {
                while Instant::now() < until {
                    std::hint::spin_loop();
                }
            });
        }
    });
}

/// A setting that depends on the pair list's length (the records' ring, the kernel's list
/// hints), as `--record-ring` and `--list-hints` spell it.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum ListSetting {
    /// For lists of at least `RING_MIN_PAIRS` pairs.
    Auto,
    /// For any list.
    On,
    /// Never.
    Off,
}

/// Arguments of `grainfall bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scene: pile (a settled pile), fall (spheres apart: a lattice at 1.05 diameters in the
    /// pile's prism, 225 mm above the floor, random velocities up to 0.01 m/s, falling under
    /// real gravity; timed after 2000 untimed steps) or lattice (a slightly compressed cubic
    /// lattice in a box that fits it: built instantly, about 5.7 contacts per sphere, for
    /// quick profiling).
    #[arg(long, default_value = "pile")]
    case: String,
    /// Number of spheres.
    #[arg(long, default_value_t = 6000)]
    particles: usize,
    /// Worker threads.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Timed steps.
    #[arg(long, default_value_t = 2000)]
    steps: u64,
    /// Time the steps in this many equal segments as well (1 to --steps), and report each
    /// segment's rate, their median and the best: on a machine whose speed drifts, the best
    /// segment is the steadiest figure for comparing two builds. The steps and the state are
    /// the same whatever the count.
    #[arg(long, default_value_t = 1)]
    segments: u64,
    /// Keep every CPU busy for this long, ms, just before the timing (0 to 60,000): a VM's
    /// CPUs left idle during the set-up ran the first 50–70 ms of a two-thread run at less
    /// than one thread's speed, their host's doing, not the engine's. Only the CPUs spin: the
    /// steps and the state are the same whatever the time.
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(0..=60_000))]
    warm_up_ms: u64,
    /// Folder for the cached settled piles.
    #[arg(long, default_value = "target/grainfall-bench")]
    cache: PathBuf,
    /// Use this prepared sample (from `grainfall prepare`) as the pile instead of building one;
    /// --particles is then ignored.
    #[arg(long)]
    sample: Option<PathBuf>,
    /// Put the spheres in random slot order first (as after random placement).
    #[arg(long)]
    shuffle: bool,
    /// Do not renumber spheres along a space-filling curve at neighbour rebuilds.
    #[arg(long)]
    no_reorder: bool,
    /// Search neighbours on one grid sized by the largest sphere, never by size classes (as
    /// before the classes existed; the list and the results are the same).
    #[arg(long)]
    one_grid: bool,
    /// Instruction set of the contact kernels: auto (the widest this CPU has), scalar, avx2
    /// or avx512. All give the same bits.
    #[arg(long, default_value = "auto")]
    simd: String,
    /// Software pipelining of the sphere-pair kernel (the next block's geometry issued before
    /// this block's law): auto (on for the paper's law, except on AMD Zen and Zen+, whose 128-bit
    /// FP units it slows; off for a contact dashpot or the contact options, whose spills it
    /// adds to), on or off. The bits are the same either way.
    #[arg(long, value_enum, default_value_t = PipelineArg::Auto)]
    pipeline: PipelineArg,
    /// The records' ring on one thread (the kernel also writes each pair's records into a few
    /// hundred kilobytes of slots reused in turn, which the gather reads, the records
    /// themselves then stored past the caches by a run's last step alone): auto (for lists of
    /// 65,536 pairs or more), on
    /// or off. The bits are the same either way.
    #[arg(long, value_enum, default_value_t = ListSetting::Auto)]
    record_ring: ListSetting,
    /// The pair kernel's hints for the list's lines ahead of it (`_mm_prefetch` of the history,
    /// the pair list and one second sphere per eight pairs), and the sphere–wall kernel's for
    /// its spheres' lines 32 pairs ahead: auto (for lists of 65,536 pairs or more), on or off.
    /// The bits are the same either way.
    #[arg(long, value_enum, default_value_t = ListSetting::Auto)]
    list_hints: ListSetting,
    /// Times every chunk of the timed steps' pass over the pairs and the gather, thread by
    /// thread, and prints per thread the chunks it ran per step, their mean time, the
    /// sphere–wall pairs' and the time in a team's pass outside any chunk (JSON:
    /// `chunk_times`, with each chunk's mean time and the thread that ran it most). Compared
    /// chunk by chunk with a one-thread run, it tells a thread the host slows (all its chunks
    /// slower) from a costly boundary between the shares and from waiting. The same bits; the
    /// clock costs a few per cent at most.
    #[arg(long)]
    chunk_times: bool,
    /// How a pile that is not cached yet is settled: lattice (at the study's gravity from a
    /// jittered lattice; about 230,000 steps), ramp (the same lattice collapsed at real gravity,
    /// which then is lowered to the study's; about 16,000 steps), or auto (ramp from 20000
    /// spheres on, lattice below). Each is cached under its own name. With --sample: auto takes
    /// the sample as it is, ramp settles it first by the same ramp down to the sample's own
    /// gravity (cached as CACHE/<stem>-<state hash>-ramp.sample; `settled_sample` in --json).
    #[arg(long, default_value = "auto")]
    settle: String,
    /// Damping model of the timed steps: paper (beta 0.002, the study's drop) or tsuji (beta
    /// 0.3: a contact dashpot, needed by --tangential-damping x_gammat).
    #[arg(long, default_value = "paper")]
    damping: String,
    #[command(flatten)]
    contact: super::contact::ContactArgs,
    /// Run every second segment with one setting changed, KEY=VALUE: pipeline=on|off,
    /// simd=scalar|avx2|avx512, record-ring=auto|on|off or list-hints=auto|on|off (all give
    /// the same bits, so the run
    /// is one trajectory either way). With --segments 2 or more; reports each setting's median
    /// segment and the median ratio of each pair of neighbouring segments (alternate over
    /// main): on a machine whose speed drifts by minutes, the two settings meet the same drift.
    #[arg(long, value_name = "KEY=VALUE")]
    alternate: Option<String>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// A setting that `--alternate` changes between segments.
#[derive(Clone, Copy, Debug)]
enum Alternate {
    Pipeline(Pipelining),
    Simd(SimdPath),
    Ring(RecordRing),
    Hints(ListHints),
}

impl Alternate {
    /// `--alternate`'s KEY=VALUE.
    fn parse(text: &str) -> Result<Alternate> {
        let (key, value) = text.split_once('=').unwrap_or((text, ""));
        Ok(match (key, value) {
            ("pipeline", "on") => Alternate::Pipeline(Pipelining(true)),
            ("pipeline", "off") => Alternate::Pipeline(Pipelining(false)),
            ("simd", v) if v != "auto" => Alternate::Simd(SimdPath::from_name(v)?),
            ("record-ring", "auto") => Alternate::Ring(RecordRing::Auto),
            ("record-ring", "on") => Alternate::Ring(RecordRing::On),
            ("record-ring", "off") => Alternate::Ring(RecordRing::Off),
            ("list-hints", "auto") => Alternate::Hints(ListHints::Auto),
            ("list-hints", "on") => Alternate::Hints(ListHints::On),
            ("list-hints", "off") => Alternate::Hints(ListHints::Off),
            _ => bail!(
                "--alternate {text}: unknown (allowed: pipeline=on|off, simd=scalar|avx2|avx512, record-ring=auto|on|off, list-hints=auto|on|off)"
            ),
        })
    }

    /// Applies the setting to `sim` and returns the one it replaced.
    fn swap(self, sim: &mut Simulation) -> Result<Alternate> {
        Ok(match self {
            Alternate::Pipeline(p) => {
                let old = sim.pipelining();
                sim.set_pipelining(p);
                Alternate::Pipeline(old)
            }
            Alternate::Simd(p) => {
                let old = sim.simd();
                sim.set_simd(p)?;
                Alternate::Simd(old)
            }
            Alternate::Ring(r) => {
                let old = sim.record_ring();
                sim.set_record_ring(r);
                Alternate::Ring(old)
            }
            Alternate::Hints(h) => {
                let old = sim.list_hints();
                sim.set_list_hints(h);
                Alternate::Hints(old)
            }
        })
    }
}

/// Spheres from which `--settle auto` settles the pile by the gravity ramp rather than at the
/// study's gravity (the 6000 pile stays the one settled at the study's gravity, bit for bit).
const RAMP_FROM: usize = 20_000;

/// The study's gravity (1/1000 of real gravity, its mass scaling), m/s^2.
const G_STUDY: f64 = 9.81e-3;

/// Real gravity, at which the ramp's pile collapses, m/s^2.
const G_FAST: f64 = 9.81;

/// Unbalanced force ratio under which a pile counts as settled (both ways of settling).
const SETTLED_UFR: f64 = 0.02;

/// How the bench's pile is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Settle {
    /// At the study's gravity from a jittered lattice (the 6000 pile; slow: its free fall and
    /// collapse at 1/1000 g take about 230,000 steps).
    Lattice,
    /// The same lattice collapsed at real gravity (velocities scaled to match), gravity then
    /// lowered step by step to the study's, then held until it is in equilibrium.
    Ramp,
}

impl Settle {
    fn from_name(name: &str, n: usize) -> Result<Settle> {
        match name {
            "auto" if n >= RAMP_FROM => Ok(Settle::Ramp),
            "auto" | "lattice" => Ok(Settle::Lattice),
            "ramp" => Ok(Settle::Ramp),
            other => {
                bail!("--settle {other}: unknown way of settling (allowed: auto, lattice, ramp)")
            }
        }
    }

    fn name(self) -> &'static str {
        match self {
            Settle::Lattice => "lattice",
            Settle::Ramp => "ramp",
        }
    }

    /// The cache file of the pile of `n` spheres settled this way (the lattice pile keeps the
    /// name it always had, so cached piles stay valid).
    fn path(self, n: usize, cache: &std::path::Path) -> PathBuf {
        match self {
            Settle::Lattice => cache.join(format!("pile-{n}.sample")),
            Settle::Ramp => cache.join(format!("pile-{n}-ramp.sample")),
        }
    }
}

/// How the pile was got: steps and wall-clock seconds of its settling where it was settled in
/// this process (`None` where it came from the cache).
struct Setup {
    settled_here: Option<(u64, f64)>,
}

/// The pile's scene before settling: the paper's aluminium in a 130 mm square prism scaled
/// with N (so the pile's height stays that of the 6000 one), on a lattice at 1.02 diameters
/// with random velocities up to `velocity` (m/s), a contact dashpot (beta 0.3) and dt 0.2 of
/// the Rayleigh time, gravity `gravity` (m/s^2, downwards).
fn pile_scene(n: usize, gravity: f64, velocity: f64) -> Result<Simulation> {
    let width = 0.130 * (n as f64 / 6000.0).sqrt();
    let model = ContactModel {
        damping: DampingModel::from_name("tsuji", 0.3)?,
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -gravity));
    let m = sim.add_material(Material::paper_aluminium())?;
    sim.walls
        .add_box(Vec3::ZERO, Vec3::new(width, width, 2.0))?;
    sim.walls
        .walls
        .iter_mut()
        .for_each(|w| w.area = w.area.map(|_| width * width));
    LatticeFill {
        count: n,
        radius: 0.004,
        spread: 0.0,
        lo: Vec3::ZERO,
        hi_xy: (width, width),
        spacing: 1.02,
        velocity,
        seed: 5,
    }
    .apply(&mut sim, m)?;
    sim.set_dt_fraction(0.2)?;
    sim.set_threads(0)?;
    Ok(sim)
}

/// The bench's settled pile of `n` spheres, from the cache or settled now (then cached): the
/// paper's aluminium settled with a contact dashpot (not timed); `run` then switches it to the
/// paper's damping at beta 0.002 and friction 0.18.
fn settled_pile(n: usize, cache: &std::path::Path, settle: Settle) -> Result<(Simulation, Setup)> {
    let path = settle.path(n, cache);
    if let Ok(s) = Sample::load(&path) {
        return Ok((s.sim, Setup { settled_here: None }));
    }
    eprintln!(
        "bench: settling a pile of {n} spheres ({}; once; cached in {})",
        settle.name(),
        path.display()
    );
    let t = Instant::now();
    let sim = match settle {
        Settle::Lattice => lattice_settle(n)?,
        Settle::Ramp => ramp_settle(n)?,
    };
    let settled_here = Some((sim.steps, t.elapsed().as_secs_f64()));
    let sim = save_pile(sim, cache, &path)?;
    Ok((sim, Setup { settled_here }))
}

/// Settles at the study's gravity from the lattice with velocities up to 0.01 m/s: about
/// 230,000 steps for 6000 spheres (most of them the slow free fall and collapse).
fn lattice_settle(n: usize) -> Result<Simulation> {
    let mut sim = pile_scene(n, G_STUDY, 0.01)?;
    let mut steps = 0;
    while steps < 400_000 {
        sim.run(2000)?;
        steps += 2000;
        let c = coordination(&sim).particles;
        if c > 3.0 && unbalanced_force_ratio(&sim) < SETTLED_UFR {
            break;
        }
    }
    Ok(sim)
}

/// Settles by the gravity ramp, in about 16,000 steps whatever N (the pile's height does not
/// change with N): 16,000 for 48000 spheres, 17,000 for 6000.
///
/// 1. Collapse at real gravity. In the rigid limit (overlaps far below the radius at either
///    gravity) the collapse of the lattice under gravity g with velocities v is the same motion
///    as under G with velocities v sqrt(G/g), only sqrt(G/g) times faster: the Hertz dashpot's
///    restitution does not depend on the impact speed, and friction has no scale. So the
///    lattice collapses at G = 9.81 m/s^2 with the lattice pile's velocities times sqrt(1000)
///    (6000 to 7000 steps instead of 230,000), until it is in equilibrium there.
/// 2. Gravity is lowered to the study's by a factor 10 every 3000 steps (90 chunks of 100
///    steps). At the study's gravity a contact's overlap is about 2e-8 m, so a velocity of
///    2e-5 m/s already opens it: the ramp must take the pile's kinetic energy down with the
///    load. The contact dashpot does not damp the pile's slow collective motion (on 6000
///    spheres, with the dashpot alone, the pile then took 45,000 steps to come back to
///    equilibrium and still lost 0.05 contacts per sphere with 7 neighbour rebuilds in 1000
///    timed steps), and a strong velocity damping makes it creep (the paper's damping at beta
///    0.3: 41,000 steps). A global velocity quench does it (the "quick-min" of energy
///    minimisation): before each step, where the power of the undamped resultants on the
///    spheres' velocities is negative, all velocities and spins are set to zero. On 6000
///    spheres the quenched ramp in 9000 steps gives 4.44 sphere contacts per sphere (the
///    lattice pile: 4.41); in 4500 steps 4.33, in 3000 steps 4.20 (still settling).
/// 3. Held at the study's gravity, still quenched, until in equilibrium (unbalanced force
///    ratio below 0.02, as the lattice pile): 1000 steps for 6000 spheres.
///
/// The quench is deterministic (a serial sum in slot order), so the pile is the same for any
/// number of threads.
fn ramp_settle(n: usize) -> Result<Simulation> {
    let mut sim = pile_scene(n, G_FAST, 0.01 * (G_FAST / G_STUDY).sqrt())?;
    ramp(&mut sim, G_STUDY)?;
    Ok(sim)
}

/// The ramp's three phases (see [`ramp_settle`]) on a scene already at real gravity with its
/// settling dashpot: collapse, gravity lowered to `target` (m/s^2, downwards) with the
/// quench, then held there until in equilibrium.
fn ramp(sim: &mut Simulation, target: f64) -> Result<()> {
    let report = |sim: &Simulation, what: &str| {
        eprintln!(
            "bench: {what}: step {}, gravity {:.3e} m/s^2, {:.3} contacts/sphere, unbalanced force ratio {:.4}",
            sim.steps,
            -sim.params.gravity.z,
            coordination(sim).particles,
            unbalanced_force_ratio(sim)
        )
    };
    let settled = |sim: &Simulation| {
        coordination(sim).particles > 3.0 && unbalanced_force_ratio(sim) < SETTLED_UFR
    };
    let start = sim.steps;
    while sim.steps < start + 100_000 {
        sim.run(1000)?;
        if settled(sim) {
            break;
        }
    }
    report(sim, "collapsed at real gravity");
    for k in 1..=RAMP_CHUNKS {
        let g = ramp_gravity(G_FAST, target, k);
        sim.params.gravity = Vec3::new(0.0, 0.0, -g);
        sim.invalidate_forces();
        run_quenched(sim, RAMP_CHUNK_STEPS)?;
    }
    sim.params.gravity = Vec3::new(0.0, 0.0, -target);
    sim.invalidate_forces();
    report(sim, "gravity lowered to the target");
    let end = sim.steps + 100_000;
    while sim.steps < end {
        run_quenched(sim, 1000)?;
        if settled(sim) {
            break;
        }
    }
    report(sim, "held at the target gravity");
    if !settled(sim) {
        eprintln!(
            "bench: warning: the pile is not in equilibrium after {} steps",
            sim.steps
        );
    }
    Ok(())
}

/// A sample (e.g. an imported loose packing) settled by the gravity ramp, from the cache or
/// settled now (then cached as `CACHE/<stem>-<state hash>-ramp.sample`, so a changed sample
/// is settled again): the sample's spheres, walls and dt collapse at real gravity with the
/// ramp's settling dashpot (Tsuji, beta 0.3), gravity is lowered to the sample's own with the
/// quench and held there until in equilibrium; the sample's damping model is then restored.
/// Returns the settled sample's path beside the simulation.
fn settled_sample(
    path: &std::path::Path,
    cache: &std::path::Path,
) -> Result<(Simulation, Setup, PathBuf)> {
    let sample = Sample::load(path)?;
    let g = sample.sim.params.gravity;
    if g.x != 0.0 || g.y != 0.0 || !(g.z < 0.0 && -g.z < G_FAST) {
        bail!(
            "--settle ramp: {}: the sample's gravity ({}, {}, {}) m/s^2 must point down (-z) and be weaker than {G_FAST} m/s^2 (the ramp lowers it from there)",
            path.display(),
            g.x,
            g.y,
            g.z
        );
    }
    let stem = path
        .file_stem()
        .map_or_else(|| "sample".into(), |s| s.to_string_lossy().into_owned());
    let out = cache.join(format!(
        "{stem}-{:016x}-ramp.sample",
        state_hash(&sample.sim)
    ));
    if let Ok(s) = Sample::load(&out) {
        return Ok((s.sim, Setup { settled_here: None }, out));
    }
    eprintln!(
        "bench: settling {} by the gravity ramp (once; cached in {})",
        path.display(),
        out.display()
    );
    let t = Instant::now();
    let Sample {
        program_version,
        scenario,
        preparation,
        mut sim,
    } = sample;
    let steps0 = sim.steps;
    let damping = sim.params.model.damping;
    sim.params.model.damping = DampingModel::from_name("tsuji", 0.3)?;
    sim.params.gravity = Vec3::new(0.0, 0.0, -G_FAST);
    sim.invalidate_forces();
    ramp(&mut sim, -g.z)?;
    sim.params.model.damping = damping;
    sim.invalidate_forces();
    let settled_here = Some((sim.steps - steps0, t.elapsed().as_secs_f64()));
    std::fs::create_dir_all(cache).with_context(|| format!("cannot create {}", cache.display()))?;
    let sample = Sample {
        program_version,
        scenario,
        preparation,
        sim,
    };
    sample.save(&out)?;
    Ok((sample.sim, Setup { settled_here }, out))
}

fn save_pile(
    sim: Simulation,
    cache: &std::path::Path,
    path: &std::path::Path,
) -> Result<Simulation> {
    std::fs::create_dir_all(cache).with_context(|| format!("cannot create {}", cache.display()))?;
    let sample = Sample {
        program_version: env!("CARGO_PKG_VERSION").into(),
        scenario: Scenario::default(),
        preparation: PreparationReport::default(),
        sim,
    };
    sample.save(path)?;
    Ok(sample.sim)
}

/// The fall: spheres apart, on a lattice in the pile's prism (side walls and a floor 225 mm
/// below), with small random velocities so that they also move relative to each other.
fn fall(n: usize) -> Result<Simulation> {
    let width = 0.130 * (n as f64 / 6000.0).sqrt();
    let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
    let m = sim.add_material(Material::paper_aluminium())?;
    sim.walls
        .add_box(Vec3::ZERO, Vec3::new(width, width, 2.0))?;
    if let Some(t) = sim.walls.index("top") {
        sim.walls.walls[t].active = false;
    }
    LatticeFill {
        count: n,
        radius: 0.004,
        spread: 0.0,
        lo: Vec3::new(0.0, 0.0, 0.225),
        hi_xy: (width, width),
        spacing: 1.05,
        velocity: 0.01,
        seed: 5,
    }
    .apply(&mut sim, m)?;
    sim.set_dt_fraction(0.2)?;
    Ok(sim)
}

/// A cubic lattice of the paper's aluminium, compressed by 1e-4 of the diameter, in a box that
/// fits it exactly, so every sphere touches its neighbours.
fn lattice(n: usize) -> Result<Simulation> {
    let side = ((n as f64 / 1.3).cbrt()).ceil() as usize;
    let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81e-3));
    let m = sim.add_material(Material::paper_aluminium())?;
    compressed_lattice(&mut sim, m, n, 0.004, side, side, 0.001, 11)?;
    sim.set_dt_fraction(0.2)?;
    Ok(sim)
}

/// The CPU's model name, from /proc/cpuinfo where there is one.
fn cpu_model() -> Option<String> {
    let s = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("model name"))?;
    Some(line.split_once(':')?.1.trim().to_string())
}

/// Which CPU this is beyond its model name, which clouds often shorten ("AMD EPYC" is a Zen 1
/// and a Zen 3, whose speeds differ widely): vendor, family, model and stepping from
/// /proc/cpuinfo, the microarchitecture they name where known, and the data caches one core
/// sees (KiB, from sysfs). Fields a system does not give are null.
fn cpu_id() -> serde_json::Value {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |name: &str| {
        info.lines()
            .find(|l| l.split(':').next().map(str::trim) == Some(name))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
    };
    let num = |name: &str| field(name).and_then(|v| v.parse::<u32>().ok());
    let vendor = field("vendor_id");
    let (family, model) = (num("cpu family"), num("model"));
    let cache = |level: u32| -> Option<u64> {
        let dir = std::fs::read_dir("/sys/devices/system/cpu/cpu0/cache").ok()?;
        dir.flatten().find_map(|e| {
            let read = |f: &str| std::fs::read_to_string(e.path().join(f)).ok();
            let lv: u32 = read("level")?.trim().parse().ok()?;
            let ty = read("type")?;
            if lv != level || ty.trim() == "Instruction" {
                return None;
            }
            let size = read("size")?;
            let size = size.trim();
            let (n, unit) = size.split_at(size.find(|c: char| !c.is_ascii_digit())?);
            let n: u64 = n.parse().ok()?;
            match unit {
                "K" => Some(n),
                "M" => Some(n * 1024),
                _ => None,
            }
        })
    };
    serde_json::json!({
        "vendor": vendor,
        "family": family,
        "model": model,
        "stepping": num("stepping"),
        "microarchitecture": microarchitecture(vendor.as_deref(), family, model),
        "l1d_kib": cache(1),
        "l2_kib": cache(2),
        "l3_kib": cache(3),
    })
}

/// The microarchitecture of the x86 CPUs this project's machines have been (and their close
/// kin), from vendor, family and model; None for the rest.
fn microarchitecture(
    vendor: Option<&str>,
    family: Option<u32>,
    model: Option<u32>,
) -> Option<&'static str> {
    Some(match (vendor?, family?, model?) {
        ("AuthenticAMD", 23, 0x00..=0x0f) => "Zen 1",
        ("AuthenticAMD", 23, 0x10..=0x2f) => "Zen+",
        ("AuthenticAMD", 23, 0x30..=0xff) => "Zen 2",
        ("AuthenticAMD", 25, 0x00..=0x0f | 0x20..=0x5f) => "Zen 3",
        ("AuthenticAMD", 25, 0x10..=0x1f | 0x60..=0xaf) => "Zen 4",
        ("AuthenticAMD", 26, _) => "Zen 5",
        ("GenuineIntel", 6, 0x55) => "Skylake-SP / Cascade Lake",
        ("GenuineIntel", 6, 0x6a | 0x6c) => "Ice Lake-SP",
        ("GenuineIntel", 6, 0x8f) => "Sapphire Rapids",
        ("GenuineIntel", 6, 0xcf) => "Emerald Rapids",
        ("GenuineIntel", 6, 0xad | 0xae) => "Granite Rapids",
        _ => return None,
    })
}

/// The CPU features that decide which kernel path runs and how fast, as the running process
/// detects them (so a figure from an AVX2-only machine is never mistaken for an AVX-512 one).
fn cpu_flags() -> serde_json::Value {
    #[cfg(target_arch = "x86_64")]
    {
        serde_json::json!({
            "avx2": std::arch::is_x86_feature_detected!("avx2"),
            "avx512f": std::arch::is_x86_feature_detected!("avx512f"),
            "fma": std::arch::is_x86_feature_detected!("fma"),
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        serde_json::json!({ "avx2": false, "avx512f": false, "fma": false })
    }
}

/// The logical CPUs this process may run on (its affinity mask and cgroup quota included).
fn logical_cpus() -> Option<usize> {
    std::thread::available_parallelism().ok().map(|n| n.get())
}

fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resets the process's peak resident set (VmHWM) to its present size (Linux 4.0 on, through
/// `/proc/self/clear_refs`); false where that is not possible.
fn reset_peak_memory() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Hands the allocator's free heap back to the system where the allocator can (glibc's
/// `malloc_trim`); elsewhere nothing.
fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim takes no pointers; it only returns free heap pages to the kernel.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// The median of `x` (the mean of the middle two for an even count; NaN for none).
fn median_of(x: &[f64]) -> f64 {
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    match s.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// Runs `grainfall bench`.
pub fn run(a: BenchArgs) -> Result<()> {
    if a.particles == 0 || a.steps == 0 {
        bail!("--particles and --steps must be at least 1");
    }
    if a.segments == 0 || a.segments > a.steps {
        bail!(
            "--segments {}: out of range (allowed: 1 to --steps, {})",
            a.segments,
            a.steps
        );
    }
    let alternate = a.alternate.as_deref().map(Alternate::parse).transpose()?;
    if alternate.is_some() && a.segments < 2 {
        bail!(
            "--alternate needs --segments 2 or more (allowed: 2 to --steps, {}; it is {})",
            a.steps,
            a.segments
        );
    }
    match a.case.as_str() {
        "pile" | "lattice" | "fall" => {}
        other => bail!("--case {other}: unknown case (allowed: pile, fall, lattice)"),
    }
    let settle = Settle::from_name(&a.settle, a.particles)?;
    // A given sample is taken as it is unless --settle ramp asks for it to be settled first.
    let settle_sample = match (&a.sample, a.settle.as_str()) {
        (Some(_), "ramp") => true,
        (Some(_), "auto") => false,
        (Some(_), other) => bail!(
            "--settle {other}: a --sample is taken as it is (auto) or settled by the gravity ramp (ramp); lattice settles only the built pile"
        ),
        (None, _) => false,
    };
    let mut settled_path = None;
    let (mut sim, setup) = match (&a.sample, a.case.as_str()) {
        (_, "lattice") => (lattice(a.particles)?, Setup { settled_here: None }),
        (_, "fall") => (fall(a.particles)?, Setup { settled_here: None }),
        (Some(path), _) if settle_sample => {
            let (sim, setup, out) = settled_sample(path, &a.cache)?;
            settled_path = Some(out);
            (sim, setup)
        }
        (Some(path), _) => (Sample::load(path)?.sim, Setup { settled_here: None }),
        (None, _) => settled_pile(a.particles, &a.cache, settle)?,
    };
    let particles = sim.particles.len();
    sim.params.model.damping = match a.damping.as_str() {
        "paper" => DampingModel::from_name("paper", 0.002)?,
        "tsuji" => DampingModel::from_name("tsuji", 0.3)?,
        other => bail!("--damping {other}: unknown (allowed: paper, tsuji)"),
    };
    sim.params.model = sim
        .params
        .model
        .with_options(a.contact.options(Default::default())?);
    sim.params.model.check()?;
    sim.materials[0].friction = 0.18;
    sim.materials[0].rolling_friction = a.contact.rolling_friction.unwrap_or(0.0);
    if let Some(s) = sim.walls.index("support") {
        sim.walls.walls[s].active = false;
    }
    sim.params.reorder = !a.no_reorder;
    sim.set_size_classes(!a.one_grid);
    if a.shuffle {
        use rand::{seq::SliceRandom, SeedableRng};
        let mut order: Vec<usize> = (0..sim.particles.len()).collect();
        order.shuffle(&mut rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3));
        sim.particles.permute(&order);
        sim.contacts = Default::default();
    }
    sim.set_threads(a.threads)?;
    sim.set_simd(SimdPath::from_name(&a.simd)?)?;
    match a.pipeline {
        PipelineArg::Auto => sim.set_pipelining_auto(),
        PipelineArg::On => sim.set_pipelining(Pipelining(true)),
        PipelineArg::Off => sim.set_pipelining(Pipelining(false)),
    }
    sim.set_record_ring(match a.record_ring {
        ListSetting::Auto => RecordRing::Auto,
        ListSetting::On => RecordRing::On,
        ListSetting::Off => RecordRing::Off,
    });
    sim.set_list_hints(match a.list_hints {
        ListSetting::Auto => ListHints::Auto,
        ListSetting::On => ListHints::On,
        ListSetting::Off => ListHints::Off,
    });
    sim.invalidate();
    let grid_pre = sim.pipeline().neighbor_grid().clone();
    sim.run(1)?;
    // The fall is timed once it is under way (about 0.3 m/s after 2000 steps).
    let mut warmup = 1u64;
    if a.case == "fall" {
        sim.run(1999)?;
        warmup += 1999;
    }
    // The peak memory is that of the timed run: the high-water mark is reset here (after
    // the pile was settled or loaded) where the kernel allows it; where it does not, the peak
    // includes the setup if the pile was settled in this process. The settling's freed heap
    // goes back to the system first, so that the timed run's resident set is close to that
    // of a run that loads the pile from the cache.
    let setup_peak = peak_memory_bytes();
    if setup.settled_here.is_some() {
        release_free_memory();
    }
    let peak_reset = reset_peak_memory();
    let includes_setup = !peak_reset && setup.settled_here.is_some();
    let c0 = coordination(&sim);
    let ufr0 = unbalanced_force_ratio(&sim);
    let t_from = sim.time;
    let builds0 = sim.contacts.builds;
    let wall_builds0 = sim.pipeline().wall_builds;
    let grid0 = sim.pipeline().neighbor_grid().clone();
    warm_up(a.warm_up_ms);
    if a.chunk_times {
        sim.set_chunk_times(true);
    }
    let t = Instant::now();
    let mut segment_rates = Vec::with_capacity(a.segments as usize);
    for s in 0..a.segments {
        // Segment s ends at step (s + 1) steps / segments, so the segments add up to --steps.
        let n = (s + 1) * a.steps / a.segments - s * a.steps / a.segments;
        // With --alternate, the odd segments run with the other setting.
        let swapped = match alternate.filter(|_| s % 2 == 1) {
            Some(alt) => Some(alt.swap(&mut sim)?),
            None => None,
        };
        let ts = Instant::now();
        sim.run(n)?;
        segment_rates.push(particles as f64 * n as f64 / ts.elapsed().as_secs_f64());
        if let Some(main) = swapped {
            main.swap(&mut sim)?;
        }
    }
    let secs = t.elapsed().as_secs_f64();
    let rate = particles as f64 * a.steps as f64 / secs;
    let best = segment_rates.iter().copied().max_by(f64::total_cmp);
    let median = median_of(&segment_rates);
    let c = coordination(&sim);
    let ufr = unbalanced_force_ratio(&sim);
    let finite = |x: f64| x.is_finite().then_some(x);
    let grid = sim.pipeline().neighbor_grid();
    let listed = grid.pairs_total - grid0.pairs_total;
    let checked = grid.candidates_total - grid0.candidates_total;
    let mut out = serde_json::json!({
        "case": a.case,
        "particles": particles,
        "steps": a.steps,
        "threads": a.threads,
        "simd": sim.simd().name(),
        "cpu": cpu_model(),
        "cpu_flags": cpu_flags(),
        "logical_cpus": logical_cpus(),
        "dt_s": sim.params.dt,
        "wall_s": secs,
        "particle_steps_per_s": rate,
        "segments": a.segments,
        "segment_particle_steps_per_s": segment_rates,
        "median_segment_particle_steps_per_s": median,
        "best_segment_particle_steps_per_s": best,
        "mean_contacts_per_particle": c.particles,
        "contacts_per_particle_at_start": c0.particles,
        "unbalanced_force_ratio_at_start": finite(ufr0),
        "unbalanced_force_ratio_at_end": finite(ufr),
        "mean_wall_contacts_per_particle": c.walls,
        "neighbor_pairs_per_particle": sim.contacts.num_pairs() as f64 / particles as f64,
        "neighbor_rebuilds": sim.contacts.builds - builds0,
        "wall_list_rebuilds": sim.pipeline().wall_builds - wall_builds0,
        "neighbor_rebuilds_per_1000_steps": (sim.contacts.builds - builds0) as f64 * 1000.0 / a.steps as f64,
        "neighbor_size_classes": grid.classes,
        "neighbor_candidates_checked": checked,
        "neighbor_pairs_listed": listed,
        "neighbor_candidates_per_listed_pair": (listed > 0).then(|| checked as f64 / listed as f64),
        "one_grid": a.one_grid,
        "untimed_steps": warmup,
        "timed_from_s": t_from,
        "timed_to_s": sim.time,
        "peak_memory_bytes": peak_memory_bytes(),
        "peak_memory_includes_setup": includes_setup,
        "peak_memory_before_timing_bytes": setup_peak,
        "settle": match (&a.sample, a.case.as_str()) {
            (None, "pile") => Some(settle.name()),
            (Some(_), "pile") if settle_sample => Some("ramp"),
            _ => None,
        },
        "settle_steps": setup.settled_here.map(|s| s.0),
        "settle_wall_s": setup.settled_here.map(|s| s.1),
        "state_hash": format!("{:016x}", state_hash(&sim)),
        "shuffled": a.shuffle,
        "reorder": !a.no_reorder,
    });
    // The untimed first step's list build: in a settled pile often the only one, so that the
    // timed steps' ratio above is empty.
    let (first_listed, first_checked) = (
        grid0.pairs_total - grid_pre.pairs_total,
        grid0.candidates_total - grid_pre.candidates_total,
    );
    out["first_build_candidates_per_listed_pair"] =
        serde_json::json!((first_listed > 0).then(|| first_checked as f64 / first_listed as f64));
    // Beside the macro's object: one key more would exceed its recursion limit.
    out["cpu_id"] = cpu_id();
    out["arch"] = serde_json::json!(std::env::consts::ARCH);
    out["pair_pipelining"] = serde_json::json!(sim.pipelining().0);
    out["list_hints"] = serde_json::json!(format!("{:?}", sim.list_hints()).to_lowercase());
    out["warm_up_ms"] = serde_json::json!(a.warm_up_ms);
    // Where the last step's gather read the records' ring: its slots reused in turn, and
    // those of their own.
    out["record_ring"] = serde_json::json!(sim
        .pipeline()
        .record_ring_slots()
        .map(|(reused, own)| serde_json::json!({"reused": reused, "own": own})));
    out["settled_sample"] = serde_json::json!(settled_path.map(|p| p.display().to_string()));
    let alternated = a.alternate.as_ref().map(|setting| {
        let (main, alt): (Vec<f64>, Vec<f64>) = (
            segment_rates.iter().step_by(2).copied().collect(),
            segment_rates.iter().skip(1).step_by(2).copied().collect(),
        );
        let ratios: Vec<f64> = main.iter().zip(&alt).map(|(m, x)| x / m).collect();
        serde_json::json!({
            "setting": setting,
            "main_median_particle_steps_per_s": median_of(&main),
            "alternate_median_particle_steps_per_s": median_of(&alt),
            "pair_ratios": ratios,
            "median_pair_ratio": median_of(&ratios),
        })
    });
    out["alternate"] = serde_json::json!(alternated);
    let chunk_times = sim.chunk_times();
    out["chunk_times"] = serde_json::to_value(&chunk_times)?;
    if a.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        println!(
            "{} {} spheres, {} threads, {}, {} steps: {:.3e} particle-steps/s ({:.2} contacts/sphere at the start, {:.2} at the end, {} rebuilds, state {})",
            a.case, particles, a.threads, sim.simd().name(), a.steps, rate, c0.particles, c.particles, out["neighbor_rebuilds"], out["state_hash"]
        );
        let flags = out["cpu_flags"]
            .as_object()
            .map(|m| {
                m.iter()
                    .filter(|(_, v)| v.as_bool() == Some(true))
                    .map(|(k, _)| k.as_str())
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .unwrap_or_default();
        let id = &out["cpu_id"];
        let which = match (id["family"].as_u64(), id["model"].as_u64()) {
            (Some(f), Some(m)) => format!(
                ", family {f} model {m}{}",
                id["microarchitecture"]
                    .as_str()
                    .map_or(String::new(), |u| format!(" ({u})"))
            ),
            _ => String::new(),
        };
        let caches = ["l2_kib", "l3_kib"]
            .iter()
            .zip(["L2", "L3"])
            .filter_map(|(k, name)| id[k].as_u64().map(|v| format!("; {name} {v} KiB")))
            .collect::<String>();
        println!(
            "machine: {}{which} ({}; {}; {} logical CPUs{caches})",
            cpu_model().unwrap_or_else(|| "unknown CPU".into()),
            std::env::consts::ARCH,
            if flags.is_empty() {
                "no avx2/avx512f/fma"
            } else {
                &flags
            },
            logical_cpus().map_or("?".into(), |n| n.to_string())
        );
        if a.segments > 1 {
            println!(
                "{} segments: median {:.3e}, best {:.3e} particle-steps/s",
                a.segments,
                median,
                best.unwrap_or(rate)
            );
        }
        if let Some(k) = &chunk_times {
            print_chunk_times(k);
        }
        if let Some(alt) = &out["alternate"].as_object() {
            let f = |k: &str| alt[k].as_f64().unwrap_or(f64::NAN);
            println!(
                "every second segment with {}: {:.3e} against {:.3e} particle-steps/s (medians); median of the {} neighbouring pairs' ratios {:.3}",
                alt["setting"].as_str().unwrap_or("?"),
                f("alternate_median_particle_steps_per_s"),
                f("main_median_particle_steps_per_s"),
                alt["pair_ratios"].as_array().map_or(0, |r| r.len()),
                f("median_pair_ratio"),
            );
        }
    }
    Ok(())
}

/// `--chunk-times` in words: a line per thread.
fn print_chunk_times(k: &grainfall::pipeline::ChunkTimes) {
    let us = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
    println!(
        "chunk times over {} passes (one per step), {:.1} µs a pass:",
        k.passes, k.pass_us
    );
    for (t, th) in k.threads.iter().enumerate() {
        println!(
            "  thread {t}: {:.1} chunks of pairs at {} µs, {:.1} chunks of spheres at {} µs{}{}",
            th.pair_chunks_per_pass,
            us(th.pair_chunk_us),
            th.gather_chunks_per_pass,
            us(th.gather_chunk_us),
            if th.walls_us_per_pass > 0.0 {
                format!(", sphere–wall pairs {:.1} µs", th.walls_us_per_pass)
            } else {
                String::new()
            },
            th.outside_chunks_us_per_pass
                .map_or(String::new(), |v| format!(
                    ", in the pass outside chunks {v:.1} µs"
                )),
        );
    }
}
