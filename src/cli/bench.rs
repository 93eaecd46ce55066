//! `grainfall bench`: throughput in particle-steps per second on named scenes.

use anyhow::{bail, Context, Result};
use clap::Args;
use grainfall::contact::{ContactModel, DampingModel};
use grainfall::io::sample::Sample;
use grainfall::io::scenario::Scenario;
use grainfall::observe::{coordination, state_hash, unbalanced_force_ratio};
use grainfall::pipeline::SimdPath;
use grainfall::protocol::pile::{compressed_lattice, LatticeFill};
use grainfall::protocol::prepare::PreparationReport;
use grainfall::{Material, Simulation, Vec3};
use std::path::PathBuf;
use std::time::Instant;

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
    /// Instruction set of the contact kernels: auto (the widest this CPU has), scalar, avx2
    /// or avx512. All give the same bits.
    #[arg(long, default_value = "auto")]
    simd: String,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// The paper's aluminium in a 130 mm square prism scaled with N, settled under gravity from a
/// jittered lattice with a contact dashpot (not timed), then switched to the paper's damping at
/// beta 0.002 and friction 0.18.
fn settled_pile(n: usize, cache: &std::path::Path) -> Result<Simulation> {
    let path = cache.join(format!("pile-{n}.sample"));
    if let Ok(s) = Sample::load(&path) {
        return Ok(s.sim);
    }
    let width = 0.130 * (n as f64 / 6000.0).sqrt();
    let model = ContactModel {
        damping: DampingModel::from_name("tsuji", 0.3)?,
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -9.81e-3));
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
        velocity: 0.01,
        seed: 5,
    }
    .apply(&mut sim, m)?;
    sim.set_dt_fraction(0.2)?;
    sim.set_threads(0)?;
    eprintln!(
        "bench: settling a pile of {n} spheres (once; cached in {})",
        path.display()
    );
    let mut steps = 0;
    while steps < 400_000 {
        sim.run(2000)?;
        steps += 2000;
        let c = coordination(&sim).particles;
        if c > 3.0 && unbalanced_force_ratio(&sim) < 0.02 {
            break;
        }
    }
    save_pile(sim, cache, &path)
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

fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Runs `grainfall bench`.
pub fn run(a: BenchArgs) -> Result<()> {
    if a.particles == 0 || a.steps == 0 {
        bail!("--particles and --steps must be at least 1");
    }
    // Whether the pile was built in this process (then the peak memory includes building it).
    let setup_here = a.sample.is_none()
        && a.case == "pile"
        && !a
            .cache
            .join(format!("pile-{}.sample", a.particles))
            .exists();
    let mut sim = match (&a.sample, a.case.as_str()) {
        (_, "lattice") => lattice(a.particles)?,
        (_, "fall") => fall(a.particles)?,
        (Some(path), _) => Sample::load(path)?.sim,
        (None, _) => settled_pile(a.particles, &a.cache)?,
    };
    let particles = sim.particles.len();
    sim.params.model.damping = DampingModel::from_name("paper", 0.002)?;
    sim.materials[0].friction = 0.18;
    match a.case.as_str() {
        "pile" | "lattice" | "fall" => {}
        other => bail!("--case {other}: unknown case (allowed: pile, fall, lattice)"),
    }
    if let Some(s) = sim.walls.index("support") {
        sim.walls.walls[s].active = false;
    }
    sim.params.reorder = !a.no_reorder;
    if a.shuffle {
        use rand::{seq::SliceRandom, SeedableRng};
        let mut order: Vec<usize> = (0..sim.particles.len()).collect();
        order.shuffle(&mut rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3));
        sim.particles.permute(&order);
        sim.contacts = Default::default();
    }
    sim.set_threads(a.threads)?;
    sim.set_simd(SimdPath::from_name(&a.simd)?)?;
    sim.invalidate();
    sim.run(1)?;
    // The fall is timed once it is under way (about 0.3 m/s after 2000 steps).
    let mut warmup = 1u64;
    if a.case == "fall" {
        sim.run(1999)?;
        warmup += 1999;
    }
    let t_from = sim.time;
    let builds0 = sim.contacts.builds;
    let wall_builds0 = sim.pipeline().wall_builds;
    let t = Instant::now();
    sim.run(a.steps)?;
    let secs = t.elapsed().as_secs_f64();
    let rate = particles as f64 * a.steps as f64 / secs;
    let c = coordination(&sim);
    let out = serde_json::json!({
        "case": a.case,
        "particles": particles,
        "steps": a.steps,
        "threads": a.threads,
        "simd": sim.simd().name(),
        "cpu": cpu_model(),
        "dt_s": sim.params.dt,
        "wall_s": secs,
        "particle_steps_per_s": rate,
        "mean_contacts_per_particle": c.particles,
        "mean_wall_contacts_per_particle": c.walls,
        "neighbor_pairs_per_particle": sim.contacts.num_pairs() as f64 / particles as f64,
        "neighbor_rebuilds": sim.contacts.builds - builds0,
        "wall_list_rebuilds": sim.pipeline().wall_builds - wall_builds0,
        "untimed_steps": warmup,
        "timed_from_s": t_from,
        "timed_to_s": sim.time,
        "peak_memory_bytes": peak_memory_bytes(),
        "peak_memory_includes_setup": setup_here,
        "state_hash": format!("{:016x}", state_hash(&sim)),
        "shuffled": a.shuffle,
        "reorder": !a.no_reorder,
    });
    if a.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        println!(
            "{} {} spheres, {} threads, {}, {} steps: {:.3e} particle-steps/s ({:.2} contacts/sphere, {} rebuilds, state {})",
            a.case, particles, a.threads, sim.simd().name(), a.steps, rate, c.particles, out["neighbor_rebuilds"], out["state_hash"]
        );
    }
    Ok(())
}
