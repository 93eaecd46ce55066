//! Helpers shared by the integration tests.
// Each test crate uses some of these.
#![allow(dead_code)]

use grainfall::io::results::ResultRow;
use grainfall::particles::ParticleSet;
use grainfall::{Simulation, Vec3};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A per-sphere vector of the state (`ParticleSet::pos`, `vel`, `omega`, `force`, `torque`).
pub type Of = fn(&ParticleSet, usize) -> Vec3;

/// The bits of the vectors `of` of every sphere, sphere by sphere, for comparing states to
/// the bit.
pub fn sphere_bits(s: &Simulation, of: &[Of]) -> Vec<u64> {
    let p = &s.particles;
    let mut v = Vec::new();
    for i in 0..p.len() {
        for f in of {
            let x = f(p, i);
            v.extend([x.x.to_bits(), x.y.to_bits(), x.z.to_bits()]);
        }
    }
    v
}

/// The bits of the tangential contact history: the spring `xi` and, `with_k_t`, its stiffness,
/// of sphere pairs and, `with_walls`, of sphere-wall contacts.
pub fn history_bits(s: &Simulation, with_walls: bool, with_k_t: bool) -> Vec<u64> {
    let mut columns = vec![&s.contacts.pair_hist];
    if with_walls {
        columns.push(&s.contacts.wall_hist);
    }
    let mut v = Vec::new();
    for h in columns.into_iter().flat_map(|c| c.iter()) {
        v.extend([h.xi.x.to_bits(), h.xi.y.to_bits(), h.xi.z.to_bits()]);
        if with_k_t {
            v.push(h.k_t.to_bits());
        }
        // An SDS rolling spring's displacement (zero without one).
        v.extend([h.roll.x.to_bits(), h.roll.y.to_bits(), h.roll.z.to_bits()]);
    }
    v
}

/// The files of `tests/data/<dir>` with what each one's error must name, from its first line
/// (`# expect: FIELD`), in file-name order.
pub fn expected_failures(dir: &str) -> Vec<(PathBuf, String)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let text = std::fs::read_to_string(&path).unwrap();
            let expect = text
                .lines()
                .next()
                .unwrap_or_default()
                .trim_start_matches("# expect:")
                .trim()
                .to_string();
            (path, expect)
        })
        .collect()
}

/// Runs the `grainfall` binary of this build with `args`: whether it succeeded, and its
/// standard output followed by its standard error.
pub fn grainfall(args: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(args)
        .output()
        .expect("grainfall runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

/// Writes `dir/measured.csv` from `rows` of (material, h0 mm, h_f mm), each with the SD
/// `sd_mm`, runs `grainfall calibrate` on it against `dir/results.csv` into `dir/out`, and
/// returns that folder with its `calibration.json` (the command's log on failure).
pub fn calibrate_against(
    dir: &std::path::Path,
    out: &str,
    rows: &[(String, String, String)],
    sd_mm: f64,
) -> (PathBuf, serde_json::Value) {
    let meas = dir.join("measured.csv");
    let mut text = String::from("material,h0_mm,h_f_mm,sd_mm\n");
    for (m, h0, hf) in rows {
        text += &format!("{m},{h0},{hf},{sd_mm}\n");
    }
    std::fs::write(&meas, &text).unwrap();
    let cal = dir.join(out);
    let (ok, log) = grainfall(&[
        "calibrate",
        "--measured",
        meas.to_str().unwrap(),
        "--results",
        dir.join("results.csv").to_str().unwrap(),
        "--out",
        cal.to_str().unwrap(),
    ]);
    assert!(ok, "{log}");
    let j = serde_json::from_str(&std::fs::read_to_string(cal.join("calibration.json")).unwrap())
        .unwrap();
    (cal, j)
}

/// The LAMMPS executable, if one with the GRANULAR package is installed.
pub fn lammps() -> Option<PathBuf> {
    let candidates: Vec<PathBuf> = match std::env::var_os("GRAINFALL_LAMMPS") {
        Some(p) => vec![PathBuf::from(p)],
        None => {
            let path = std::env::var_os("PATH").unwrap_or_default();
            std::env::split_paths(&path)
                .flat_map(|d| ["lmp", "lmp_serial", "lmp_mpi"].map(|n| d.join(n)))
                .filter(|p| p.is_file())
                .collect()
        }
    };
    candidates.into_iter().find(|p| {
        Command::new(p)
            .arg("-h")
            .output()
            .map(|o| {
                let h = String::from_utf8_lossy(&o.stdout);
                h.contains("granular") && h.contains("wall/gran")
            })
            .unwrap_or(false)
    })
}

/// The Tsuji et al. (1992) fit of the dashpot coefficient to the restitution that LAMMPS'
/// `damping tsuji` uses: c_n = alpha(e) sqrt(m* k), with k = F_n / delta = (4/3) E* a.
pub fn tsuji_alpha(e: f64) -> f64 {
    1.2728 - 4.2783 * e + 11.087 * e.powi(2) - 22.348 * e.powi(3) + 27.467 * e.powi(4)
        - 18.022 * e.powi(5)
        + 4.8218 * e.powi(6)
}

/// grainfall's Tsuji dashpot is c_n = 2 beta sqrt(m* k_n) with the tangent stiffness
/// k_n = 2 E* a = 1.5 F_n / delta, so the same law has beta = alpha / (2 sqrt(1.5)).
pub fn beta_of_lammps_e(e: f64) -> f64 {
    tsuji_alpha(e) / (2.0 * 1.5f64.sqrt())
}

/// A preparation monitor that keeps a checkpoint (in memory, labelled "stage step N", as
/// [`StopAt`] names where it stopped) at given step counts.
pub struct Taker {
    /// The scenario the checkpoints name.
    pub sc: grainfall::io::scenario::Scenario,
    /// Step counts still to checkpoint at, ascending.
    pub at: Vec<u64>,
    /// The checkpoints taken: "stage step N" and the checkpoint's bytes.
    pub taken: Vec<(String, Vec<u8>)>,
}

impl Taker {
    /// Takes checkpoints of a preparation of `sc` at the step counts `at` (ascending).
    pub fn new(sc: &grainfall::io::scenario::Scenario, at: Vec<u64>) -> Self {
        Taker {
            sc: sc.clone(),
            at,
            taken: Vec::new(),
        }
    }
}

/// The stage's name in a label of [`Taker`] or [`StopAt`] ("stage step N").
pub fn stage_of(label: &str) -> &str {
    label
        .rsplit_once(" step ")
        .map_or(label, |(stage, _)| stage)
}

impl grainfall::protocol::Monitor<grainfall::protocol::prepare::Preparation> for Taker {
    fn checkpoint_due(&mut self, steps: u64) -> bool {
        self.at.first().is_some_and(|&s| steps >= s)
    }
    fn checkpoint(
        &mut self,
        point: grainfall::protocol::ResumePoint<grainfall::protocol::prepare::Preparation>,
    ) -> grainfall::Result<()> {
        use grainfall::io::checkpoint::{encode, OutputState};
        let label = format!("{} step {}", point.state.stage.name(), point.sim.steps);
        let bytes = encode("prepare", &self.sc, None, &OutputState::default(), point)?;
        self.taken.push((label, bytes));
        self.at.remove(0);
        Ok(())
    }
}

/// A preparation monitor that stops the run (with `Error::Interrupted`) at the first check at
/// or after step `at` and keeps the stage's name, the step and `bits` of the state there: a
/// resumed run compared with a reference checkpoint taken at `at`, each stretch between two
/// checkpoints run once instead of every resume running to the end.
pub struct StopAt {
    /// The step count to stop at.
    pub at: u64,
    /// What to keep of the state.
    pub bits: fn(&Simulation) -> Vec<u64>,
    /// Where it stopped: "stage step N" and the bits there.
    pub reached: Option<(String, Vec<u64>)>,
}

impl StopAt {
    /// Stops at `at`, keeping `bits`.
    pub fn new(at: u64, bits: fn(&Simulation) -> Vec<u64>) -> Self {
        StopAt {
            at,
            bits,
            reached: None,
        }
    }

    /// Continues the preparation checkpointed in `cp` with `settings` to the stop: the stage
    /// and step reached ("stage step N") and the bits there. Panics if it ends before the stop.
    pub fn run(
        mut self,
        cp: grainfall::io::checkpoint::Checkpoint,
        settings: &grainfall::protocol::prepare::PreparationSettings,
    ) -> (String, Vec<u64>) {
        use grainfall::io::checkpoint::Stage;
        let Stage::Prepare(st) = cp.stage else {
            panic!("not a preparation checkpoint")
        };
        match grainfall::protocol::prepare::continue_prepare(cp.sim, st, settings, &mut self) {
            Err(e) => assert!(e.to_string().contains("the test's stop"), "{e}"),
            Ok(_) => panic!("the preparation ended before step {}", self.at),
        }
        self.reached.unwrap()
    }
}

/// Resumes each checkpoint of `taken` named by `picks` (indices, in order) and checks that
/// it reaches the next pick's checkpoint, at its stage and step and to the bit (`bits`), and
/// from the last pick the end's `want_end`; panics naming the stretch that differs. The
/// `n`-th pick resumes with `scenario(n)` (another thread count, say), which must accept the
/// checkpoint. Returns the report of the run from the last pick to the end.
pub fn check_stretches(
    taken: &[(String, Vec<u8>)],
    picks: &[usize],
    scenario: &dyn Fn(usize) -> grainfall::io::scenario::Scenario,
    bits: fn(&Simulation) -> Vec<u64>,
    want_end: &[u64],
) -> grainfall::protocol::prepare::PreparationReport {
    use grainfall::io::checkpoint::Checkpoint;
    assert!(!picks.is_empty(), "no checkpoint to resume");
    let decode = |k: usize| Checkpoint::from_bytes(&taken[k].1, &taken[k].0).unwrap();
    for (n, &k) in picks.iter().enumerate() {
        let (label, cp) = (&taken[k].0, decode(k));
        let sc = scenario(n);
        cp.check_resumable("prepare", &sc, label).unwrap();
        let settings = sc.preparation_settings().unwrap();
        let threads = settings.run.threads;
        match picks.get(n + 1) {
            Some(&next) => {
                let (next_label, next) = (&taken[next].0, decode(next));
                let (reached, got) = StopAt::new(next.sim.steps, bits).run(cp, &settings);
                assert_eq!(&reached, next_label, "resumed from {label}");
                assert!(
                    got == bits(&next.sim),
                    "resumed from {label} on {threads} threads: the state at {next_label} differs"
                );
                println!("resumed from {label} on {threads} threads: identical at {next_label}");
            }
            None => {
                let (end, report) = finish_preparation(cp, &settings);
                assert!(
                    bits(&end) == want_end,
                    "resumed from {label} on {threads} threads: the final state differs"
                );
                println!("resumed from {label} on {threads} threads: identical at the end");
                return report;
            }
        }
    }
    unreachable!("the last pick runs to the end")
}

/// Continues the preparation checkpointed in `cp` with `settings` to its end.
pub fn finish_preparation(
    cp: grainfall::io::checkpoint::Checkpoint,
    settings: &grainfall::protocol::prepare::PreparationSettings,
) -> (Simulation, grainfall::protocol::prepare::PreparationReport) {
    use grainfall::io::checkpoint::Stage;
    let Stage::Prepare(st) = cp.stage else {
        panic!("not a preparation checkpoint")
    };
    grainfall::protocol::prepare::continue_prepare(
        cp.sim,
        st,
        settings,
        &mut grainfall::protocol::Quiet,
    )
    .unwrap()
}

impl grainfall::protocol::Monitor<grainfall::protocol::prepare::Preparation> for StopAt {
    fn checkpoint_due(&mut self, steps: u64) -> bool {
        steps >= self.at
    }
    fn checkpoint(
        &mut self,
        point: grainfall::protocol::ResumePoint<grainfall::protocol::prepare::Preparation>,
    ) -> grainfall::Result<()> {
        let (sim, state) = (point.sim, point.state);
        let label = format!("{} step {}", state.stage.name(), sim.steps);
        self.reached = Some((label, (self.bits)(sim)));
        Err(grainfall::Error::Interrupted {
            step: sim.steps,
            message: "the test's stop".into(),
        })
    }
}

/// Probability that a binomial(n, p) count is <= k.
pub fn binomial_cdf(k: usize, n: usize, p: f64) -> f64 {
    let mut c = 0.0;
    let mut term = (1.0 - p).powi(n as i32);
    for i in 0..=n {
        if i <= k {
            c += term;
        }
        term *= (n - i) as f64 / (i + 1) as f64 * p / (1.0 - p);
    }
    c
}

/// The two-sided 99% bounds on a binomial(n, p) count: outside them with probability < 1%.
pub fn bounds99(n: usize, p: f64) -> (usize, usize) {
    let lo = (0..=n).find(|&k| binomial_cdf(k, n, p) > 0.005).unwrap();
    let hi = (0..=n).find(|&k| binomial_cdf(k, n, p) >= 0.995).unwrap();
    (lo, hi)
}

/// A made-up result row of a synthetic sweep for the calibration tests: `material` dropped at
/// `beta` from `h0_mm` to `h_f_mm` (mm), the rest placeholders (surface rule and friction NaN).
pub fn synthetic_row(material: &str, beta: f64, h0_mm: f64, h_f_mm: f64) -> ResultRow {
    ResultRow {
        test: format!("T{beta}{h0_mm}"),
        material: material.into(),
        beta,
        h0_mm,
        h_f_mm,
        h_f_surface_mm: f64::NAN,
        packing_fraction: 0.6,
        max_kinetic_j: 1.0,
        potential_at_first_contact_j: 1.0,
        kinetic_at_first_contact_j: 1.0,
        steps: 1,
        wall_clock_s: 1.0,
        damping: "paper".into(),
        particles: 6000,
        first_floor_contact_real_s: 0.2,
        reached_target: true,
        seed: None,
        replicate: 1,
        friction: f64::NAN,
        rolling_friction: f64::NAN,
    }
}

/// A run folder's summary.json without its wall-clock fields (at any depth).
pub fn summary_without_wall_clock(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("wall_clock_s");
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

/// Every file of a run folder and its `vtk/` except summary.json and hidden files, by name
/// ("/series.csv", "vtk/particles_0.vtu"), with their bytes.
pub fn run_outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for sub in ["", "vtk"] {
        for e in std::fs::read_dir(dir.join(sub)).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if p.is_file() && name != "summary.json" && !name.starts_with('.') {
                v.push((format!("{sub}/{name}"), std::fs::read(&p).unwrap()));
            }
        }
    }
    v.sort();
    v
}

/// 300 spheres of radius 2 mm (spread 0.1) of `mat` on a jittered lattice in a 30 × 30 mm box
/// 200 mm tall, with random velocities up to 0.05 m/s (seed 7): a small loose scene for the
/// energy tests.
pub fn small_box(sim: &mut Simulation, mat: u16) {
    let (w, r) = (0.03, 0.002);
    sim.walls.add_box(Vec3::ZERO, Vec3::new(w, w, 0.2)).unwrap();
    grainfall::protocol::pile::LatticeFill {
        count: 300,
        radius: r,
        spread: 0.1,
        lo: Vec3::new(0.0, 0.0, 0.005),
        hi_xy: (w, w),
        spacing: 1.05,
        velocity: 0.05,
        seed: 7,
    }
    .apply(sim, mat)
    .unwrap();
}

/// A preparation run to its end, with the checkpoints [`Taker`] kept on the way.
pub struct Checkpointed {
    /// The prepared state.
    pub sim: Simulation,
    /// Its report.
    pub report: grainfall::protocol::prepare::PreparationReport,
    /// The checkpoints: "stage step N" and the checkpoint's bytes.
    pub taken: Vec<(String, Vec<u8>)>,
}

/// Prepares `sc` to its end, keeping a checkpoint at (the first check at or after) each of the
/// step counts `at` (ascending).
pub fn prepare_with_checkpoints(
    sc: &grainfall::io::scenario::Scenario,
    at: Vec<u64>,
) -> Checkpointed {
    let mut taker = Taker::new(sc, at);
    let settings = sc.preparation_settings().unwrap();
    let (sim, report) = grainfall::protocol::prepare::prepare(&settings, &mut taker).unwrap();
    Checkpointed {
        sim,
        report,
        taken: taker.taken,
    }
}
