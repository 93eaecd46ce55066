//! Checkpoints and resume: a preparation resumed from checkpoints taken in several of its
//! stages (on other thread counts) reaches the next checkpoint, and from the last one the end,
//! bit-identical to an uninterrupted one; a drop started
//! as a child process and killed at random moments (SIGKILL, once SIGTERM), resumed each time,
//! ends with the same summary.json, series.csv and snapshots as an uninterrupted drop; a
//! checkpoint truncated at every tenth of its length is rejected with a clear error.

use crate::common;

use grainfall::io::checkpoint::{self, Checkpoint};
use grainfall::io::sample::Sample;
use grainfall::io::scenario::Scenario;
use grainfall::particles::ParticleSet;
use grainfall::protocol::prepare::PreparationReport;
use grainfall::Simulation;
use rand::{RngExt, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::Instant;

/// Serialises the heavy tests of this file, so the kill test's timings are not skewed by a
/// preparation running beside it.
static HEAVY: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn heavy() -> std::sync::MutexGuard<'static, ()> {
    HEAVY.lock().unwrap_or_else(|e| e.into_inner())
}

fn scenario() -> Scenario {
    Scenario::from_file(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/tiny.toml"
    )))
    .unwrap()
}

fn work_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainfall-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Bits of the state: positions, velocities, spins, contact history, walls, time, steps.
fn state_bits(s: &Simulation) -> Vec<u64> {
    let p = &s.particles;
    let mut v = vec![s.steps, s.time.to_bits()];
    v.extend(p.id.iter().map(|&id| id as u64));
    v.extend(common::sphere_bits(
        s,
        &[
            ParticleSet::pos,
            ParticleSet::vel,
            ParticleSet::omega,
            ParticleSet::force,
        ],
    ));
    v.extend(common::history_bits(s, true, true));
    for w in &s.walls.walls {
        v.extend([w.point.z.to_bits(), w.force.z.to_bits()]);
    }
    v.extend([s.ledger.damping.to_bits(), s.ledger.friction.to_bits()]);
    v
}

/// The report without its wall-clock times.
fn report_text(r: &PreparationReport) -> String {
    let mut r = r.clone();
    r.wall_clock_s = 0.0;
    for p in &mut r.phases {
        p.wall_clock_s = 0.0;
    }
    format!("{r:?}")
}

/// The uninterrupted preparation (one thread) and the checkpoints taken on the way: in growth,
/// in the gravity phase, in the press and with friction raised.
fn reference() -> &'static common::Checkpointed {
    static R: OnceLock<common::Checkpointed> = OnceLock::new();
    R.get_or_init(|| {
        let mut sc = scenario();
        sc.physics.threads = 1;
        common::prepare_with_checkpoints(&sc, vec![2500, 40_000, 105_200, 250_000])
    })
}

/// A prepared tiny sample file, shared by the command-line tests.
fn sample_file() -> &'static PathBuf {
    static S: OnceLock<PathBuf> = OnceLock::new();
    S.get_or_init(|| {
        let r = reference();
        let path = work_dir().join("tiny.sample");
        Sample {
            program_version: env!("CARGO_PKG_VERSION").into(),
            scenario: scenario(),
            preparation: r.report.clone(),
            sim: r.sim.clone(),
        }
        .save(&path)
        .unwrap();
        path
    })
}

#[test]
fn a_resumed_preparation_is_bit_identical_on_any_thread_count() {
    let r = reference();
    let _heavy = heavy();
    assert!(r.taken.len() >= 4, "only {} checkpoints", r.taken.len());
    // Each checkpoint resumed on 2 or 3 threads to the next one, the last to the end: the
    // uninterrupted run's states, final state and report.
    let picks: Vec<usize> = (0..r.taken.len()).collect();
    let on_threads = |n: usize| {
        let mut sc = scenario();
        sc.physics.threads = [2, 3][n % 2];
        sc
    };
    let want_end = state_bits(&r.sim);
    let report = common::check_stretches(&r.taken, &picks, &on_threads, state_bits, &want_end);
    assert_eq!(report_text(&report), report_text(&r.report));
}

#[test]
fn a_changed_scenario_or_version_is_refused_on_resume() {
    let r = reference();
    let (label, bytes) = &r.taken[1];
    let cp = Checkpoint::from_bytes(bytes, label).unwrap();
    let mut sc = scenario();
    sc.physics.beta = 0.5;
    let e = cp
        .check_resumable("prepare", &sc, "cp")
        .unwrap_err()
        .to_string();
    assert!(e.contains("physics.beta"), "{e}");
    let e = cp
        .check_resumable("drop", &scenario(), "cp")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not of `grainfall drop`"), "{e}");
    let mut other = Checkpoint::from_bytes(bytes, label).unwrap();
    other.program_version = "0.0.1".into();
    let e = other
        .check_resumable("prepare", &scenario(), "cp")
        .unwrap_err()
        .to_string();
    assert!(e.contains("0.0.1"), "{e}");
}

#[test]
fn a_truncated_or_corrupt_checkpoint_is_rejected() {
    let r = reference();
    let (_, bytes) = r.taken.last().unwrap();
    for k in 0..10 {
        let cut = bytes.len() * k / 10;
        let e = Checkpoint::from_bytes(&bytes[..cut], "cp.bin")
            .err()
            .unwrap_or_else(|| panic!("a checkpoint cut at {k}/10 was accepted"))
            .to_string();
        println!("cut at {k}/10 ({cut} bytes): {e}");
        assert!(
            e.starts_with("cp.bin: ") && (e.contains("truncated") || e.contains("empty")),
            "cut at {k}/10: {e}"
        );
    }
    let mut flipped = bytes.clone();
    let n = flipped.len();
    flipped[n / 2] ^= 0x40;
    let e = Checkpoint::from_bytes(&flipped, "cp.bin")
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("checksum"), "{e}");
    let mut version = bytes.clone();
    version[checkpoint::MAGIC.len()] = 99;
    let e = Checkpoint::from_bytes(&version, "cp.bin")
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("format version 99"), "{e}");
    // Through the command line: a clear error, no panic.
    let out = work_dir().join("truncated-run");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("checkpoint.bin"), &bytes[..bytes.len() / 2]).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(["drop", "--resume", "--sample"])
        .arg(sample_file())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("checkpoint.bin: truncated"), "{err}");
}

fn drop_cmd(out: &Path, threads: usize, resume: bool) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_grainfall"));
    c.args(["drop", "--checkpoint-every-steps", "5000", "--threads"])
        .arg(threads.to_string())
        .arg("--sample")
        .arg(sample_file())
        .arg("--out")
        .arg(out);
    if resume {
        c.arg("--resume");
    }
    c.stdout(Stdio::null()).stderr(Stdio::piped());
    c
}

#[test]
fn a_drop_killed_at_random_moments_and_resumed_ends_identical() {
    let dir = work_dir();
    let a = dir.join("uninterrupted");
    sample_file();
    let _heavy = heavy();
    let t0 = Instant::now();
    let o = drop_cmd(&a, 1, false).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let full = t0.elapsed();
    assert!(
        !a.join("checkpoint.bin").exists(),
        "a finished run keeps its checkpoint"
    );

    let seed: u64 = std::env::var("GRAINFALL_KILL_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos() as u64
        });
    println!(
        "uninterrupted drop: {:.2} s; kill seed {seed}",
        full.as_secs_f64()
    );
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let b = dir.join("interrupted");
    let mut kills = 0;
    let mut resumed_from = Vec::new();
    for attempt in 0..16 {
        let mut child = drop_cmd(&b, 1 + attempt % 3, attempt > 0).spawn().unwrap();
        let wait = full.mul_f64(rng.random_range(0.02..0.16));
        std::thread::sleep(wait);
        let sigterm = attempt == 2;
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if sigterm {
            Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status()
                .unwrap();
        } else {
            child.kill().unwrap();
        }
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(!err.contains("panicked"), "{err}");
        if sigterm && !o.status.success() {
            assert!(
                err.contains("interrupted at step") && err.contains("--resume"),
                "SIGTERM: {err}"
            );
        }
        let from = err
            .lines()
            .find(|l| l.starts_with("resuming from"))
            .map(|l| l.rsplit(' ').next().unwrap().to_string())
            .unwrap_or_else(|| "start".into());
        resumed_from.push(from);
        kills += 1;
        println!(
            "kill {kills} ({}) after {:.2} s; that attempt had started from step {}",
            if sigterm { "SIGTERM" } else { "SIGKILL" },
            wait.as_secs_f64(),
            resumed_from.last().unwrap()
        );
    }
    let o = drop_cmd(&b, 2, true).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    println!("{kills} kill points, then finished");
    assert!(
        kills >= 5,
        "only {kills} kills landed before the drop finished"
    );
    assert_eq!(
        common::summary_without_wall_clock(&a),
        common::summary_without_wall_clock(&b),
        "summary.json differs"
    );
    let (oa, ob) = (common::run_outputs(&a), common::run_outputs(&b));
    let names = |o: &[(String, Vec<u8>)]| o.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&oa), names(&ob));
    for ((name, x), (_, y)) in oa.iter().zip(&ob) {
        assert!(x == y, "{name} differs");
    }
    let series = std::fs::read_to_string(b.join("series.csv")).unwrap();
    let rows: Vec<&str> = series.lines().skip(1).collect();
    let mut t: Vec<&str> = rows.iter().map(|r| r.split(',').next().unwrap()).collect();
    t.dedup();
    assert_eq!(t.len(), rows.len(), "series.csv has duplicated rows");
}

#[test]
fn an_adaptive_step_drop_resumes_bit_identically() {
    let dir = work_dir();
    sample_file();
    let _heavy = heavy();
    let run = |out: &Path, resume: bool| {
        let mut c = drop_cmd(out, 1, resume);
        c.args(["--adaptive-dt", "0.5"]);
        c
    };
    let a = dir.join("adaptive-uninterrupted");
    let o = run(&a, false).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = common::summary_without_wall_clock(&a);
    assert_eq!(s["adaptive_dt"], true);
    let (lo, hi) = (
        s["dt_range_s"][0].as_f64().unwrap(),
        s["dt_range_s"][1].as_f64().unwrap(),
    );
    assert!(hi > lo && lo > 0.0, "dt range {lo} … {hi}");
    // Killed once a checkpoint after the start is on disk, then resumed on 2 threads.
    let b = dir.join("adaptive-interrupted");
    let mut child = run(&b, false).spawn().unwrap();
    let cp = b.join("checkpoint.bin");
    let t0 = Instant::now();
    let mut first = None;
    while child.try_wait().unwrap().is_none() && t0.elapsed().as_secs() < 120 {
        if let Ok(m) = std::fs::metadata(&cp).and_then(|m| m.modified()) {
            match first {
                None => first = Some(m),
                Some(f) if m != f => break,
                _ => {}
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let finished_already = child.try_wait().unwrap().is_some();
    child.kill().ok();
    child.wait().unwrap();
    let mut c = Command::new(env!("CARGO_BIN_EXE_grainfall"));
    c.args([
        "drop",
        "--checkpoint-every-steps",
        "5000",
        "--threads",
        "2",
        "--adaptive-dt",
        "0.5",
        "--resume",
    ])
    .arg("--sample")
    .arg(sample_file())
    .arg("--out")
    .arg(&b);
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    println!(
        "adaptive drop: dt {lo:.3e} … {hi:.3e} s; killed mid-run: {}",
        !finished_already
    );
    assert_eq!(
        common::summary_without_wall_clock(&a),
        common::summary_without_wall_clock(&b)
    );
    let (oa, ob) = (common::run_outputs(&a), common::run_outputs(&b));
    for ((name, x), (_, y)) in oa.iter().zip(&ob) {
        assert!(x == y, "{name} differs");
    }
}
