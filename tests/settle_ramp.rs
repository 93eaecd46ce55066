//! The preparation's gravity ramp (`preparation.settle_gravity_factor` k > 1): the gravity
//! settle collapses the packing at k g, lowers gravity to g over 9000 quenched steps and holds
//! it there until equilibrium.
//!
//! - It is a faster way to the same kind of packing: on the tiny sample (120 spheres) at
//!   k = 1000 the gravity stage takes a fraction of the steps of the direct settle, ends at
//!   exactly the scenario's gravity in equilibrium (the stage's own criteria), and the prepared
//!   packing fraction and coordination lie within the spread of three seeds of the direct
//!   preparation, widened by a margin (0.01 in packing fraction, 0.3 contacts per sphere: at
//!   120 spheres one seed moves them by about that much). The full-size comparison with its
//!   seeds is in docs/performance.md ("Preparation").
//! - Resumed from checkpoints taken in the collapse, the ramp and the hold, a preparation ends
//!   with the bits of the uninterrupted one (run on one thread, resumed on two).
//! - k outside 1 to 10000 is refused by name (k = 1, the default, is the direct settle: its
//!   code path is the one before the ramp existed, checked by the committed state hashes).

use crate::common;

use grainfall::io::checkpoint::Checkpoint;
use grainfall::io::scenario::Scenario;
use grainfall::observe::coordination;
use grainfall::particles::ParticleSet;
use grainfall::protocol::prepare::{prepare, PreparationReport};
use grainfall::protocol::Quiet;
use grainfall::Simulation;
use std::sync::OnceLock;

fn tiny(seed: u64, factor: f64, threads: usize) -> Scenario {
    let mut sc = Scenario::from_file(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/tiny.toml"
    )))
    .unwrap();
    sc.physics.threads = threads;
    sc.particles.seed = seed;
    sc.preparation.settle_gravity_factor = factor;
    sc
}

fn run(sc: &Scenario) -> (Simulation, PreparationReport) {
    prepare(&sc.preparation_settings().unwrap(), &mut Quiet).unwrap()
}

fn gravity_steps(r: &PreparationReport) -> u64 {
    r.phases
        .iter()
        .filter(|p| p.name.contains("gravity"))
        .map(|p| p.steps)
        .sum()
}

fn bits(s: &Simulation) -> Vec<u64> {
    common::sphere_bits(s, &[ParticleSet::pos, ParticleSet::vel, ParticleSet::omega])
}

/// The direct settle (k = 1) of seeds 1 to 3 on one thread: the packing fraction, the contacts
/// per sphere and the gravity stage's steps of each, computed once for the tests that compare
/// with them.
fn direct() -> &'static [(f64, f64, u64)] {
    static D: OnceLock<Vec<(f64, f64, u64)>> = OnceLock::new();
    D.get_or_init(|| {
        (1..=3)
            .map(|seed| {
                let (sim, r) = run(&tiny(seed, 1.0, 1));
                (
                    r.packing_fraction,
                    coordination(&sim).particles,
                    gravity_steps(&r),
                )
            })
            .collect()
    })
}

/// Seed 1 prepared with the ramp at k = 1000 on one thread, with a checkpoint every 500 steps.
fn ramped() -> &'static common::Checkpointed {
    static R: OnceLock<common::Checkpointed> = OnceLock::new();
    R.get_or_init(|| {
        common::prepare_with_checkpoints(&tiny(1, 1000.0, 1), (1..400).map(|k| k * 500).collect())
    })
}

#[test]
fn the_ramp_reaches_a_packing_like_the_direct_settle_in_fewer_steps() {
    let fractions: Vec<f64> = direct().iter().map(|d| d.0).collect();
    let contacts: Vec<f64> = direct().iter().map(|d| d.1).collect();
    let direct_steps: Vec<u64> = direct().iter().map(|d| d.2).collect();
    let sc = tiny(1, 1000.0, 1);
    let (sim, r) = (&ramped().sim, &ramped().report);
    let g = sc.physics.gravity_m_s2;
    assert_eq!(
        sim.params.gravity.z, -g,
        "gravity not back to the scenario's"
    );
    let gravity = r
        .phases
        .iter()
        .find(|p| p.name.contains("gravity"))
        .expect("a gravity phase");
    assert!(
        gravity.reached,
        "the ramped settle did not reach equilibrium"
    );
    assert!(gravity.ratio <= sc.preparation.ratio_target);
    // The collapse (at least min_steps_per_phase), the 9000-step ramp, a check of the hold.
    let steps = gravity_steps(r);
    assert!(steps >= 9000 + 1000, "{steps} steps: the ramp was skipped");
    let fewest = *direct_steps.iter().min().unwrap();
    assert!(
        steps < fewest,
        "ramp {steps} steps, direct {direct_steps:?}"
    );
    let within = |x: f64, v: &[f64], margin: f64| {
        let lo = v.iter().cloned().fold(f64::INFINITY, f64::min) - margin;
        let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + margin;
        (lo..=hi).contains(&x)
    };
    let c = coordination(sim).particles;
    println!(
        "gravity stage: ramp {steps} steps, direct {direct_steps:?}; packing {:.4} (direct {fractions:?}); contacts {c:.3} (direct {contacts:?})",
        r.packing_fraction
    );
    assert!(
        within(r.packing_fraction, &fractions, 0.01),
        "packing {} against the direct {fractions:?}",
        r.packing_fraction
    );
    assert!(
        within(c, &contacts, 0.3),
        "contacts {c} against {contacts:?}"
    );
}

/// Resumed on two threads from a checkpoint in the collapse, one in the ramp and one at the
/// start of the hold, the preparation reaches the next of those checkpoints, and from the last
/// the end, with the bits of the uninterrupted one-thread run.
#[test]
fn a_ramped_preparation_resumes_bit_identically_on_another_thread_count() {
    let sc = tiny(1, 1000.0, 1);
    let settings = sc.preparation_settings().unwrap();
    let reference = ramped();
    let growth = settings.growth_steps;
    let settle = gravity_steps(&reference.report);
    // The ramp is the 9000 steps before the hold, which here is one check (500 steps) long.
    let ramp_end = growth + settle - 500;
    let picks = [growth + 1000, ramp_end - 4500, ramp_end];
    // Each pick's checkpoint, by its index among those taken.
    let found: Vec<usize> = picks
        .iter()
        .filter_map(|&pick| {
            reference.taken.iter().position(|(l, b)| {
                l.contains("gravity")
                    && Checkpoint::from_bytes(b, l).is_ok_and(|cp| cp.sim.steps >= pick)
            })
        })
        .collect();
    assert_eq!(found.len(), picks.len(), "a checkpoint was missing");
    let on_two = |_| {
        let mut sc = sc.clone();
        sc.physics.threads = 2;
        sc
    };
    common::check_stretches(
        &reference.taken,
        &found,
        &on_two,
        bits,
        &bits(&reference.sim),
    );
}

#[test]
fn a_factor_outside_one_to_ten_thousand_is_refused_by_name() {
    for bad in [0.5, 0.0, -3.0, 2e4, f64::NAN] {
        let err = tiny(1, bad, 1)
            .preparation_settings()
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("preparation.settle_gravity_factor") && err.contains("1 to 10000"),
            "{bad}: {err}"
        );
    }
}

/// `grainfall prepare --settle-gravity-factor K` sets the key for that preparation: the sample
/// records it and its gravity phase is the ramp's (its 9000 ramp steps and more, fewer than the
/// direct settle's); a K out of range is refused by the flag's name before anything runs.
#[test]
fn the_prepare_flag_sets_the_factor() {
    use grainfall::io::sample::Sample;
    use std::process::Command;
    let dir = std::env::temp_dir().join(format!("grainfall-ramp-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("tiny.sample");
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tiny.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args([
            "prepare",
            file,
            "--threads",
            "1",
            "--settle-gravity-factor",
            "1000",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = Sample::load(&out).unwrap();
    assert_eq!(s.scenario.preparation.settle_gravity_factor, 1000.0);
    let direct_steps = direct()[0].2;
    let steps = gravity_steps(&s.preparation);
    assert!(
        steps > 9000 && steps < direct_steps,
        "gravity phase {steps} steps (direct {direct_steps})"
    );
    let o = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(["prepare", file, "--settle-gravity-factor", "0.5"])
        .arg("--out")
        .arg(dir.join("bad.sample"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("--settle-gravity-factor 0.5") && err.contains("1 to 10000"),
        "{err}"
    );
    assert!(!dir.join("bad.sample").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
