//! Bad sample files, bad checkpoints, unwritable output folders and bad drop options: each
//! gives a message naming the problem and a non-zero exit, never a panic, and fails before any
//! work starts.

use grainfall::io::checkpoint::{self, OutputState};
use grainfall::io::sample::Sample;
use grainfall::io::scenario::Scenario;
use grainfall::protocol::prepare::Preparation;
use grainfall::protocol::prepare::{start_prepare, PreparationReport};
use grainfall::protocol::ResumePoint;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn scenario() -> Scenario {
    Scenario::from_file(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/tiny.toml"
    )))
    .unwrap()
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainfall-bad-samples-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A valid (placed, not prepared) sample and a checkpoint of the same state, as bytes.
fn valid_files() -> (Vec<u8>, Vec<u8>) {
    let sc = scenario();
    let (sim, state) = start_prepare(&sc.preparation_settings().unwrap()).unwrap();
    let cp = checkpoint::encode(
        "prepare",
        &sc,
        None,
        &OutputState::default(),
        ResumePoint::<Preparation> {
            sim: &sim,
            state: &state,
        },
    )
    .unwrap();
    let sample = Sample {
        program_version: env!("CARGO_PKG_VERSION").into(),
        scenario: sc,
        preparation: PreparationReport::default(),
        sim,
    };
    (sample.to_bytes().unwrap(), cp)
}

fn grainfall(args: &[&str]) -> (bool, String, f64) {
    let t = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).to_string(),
        t.elapsed().as_secs_f64(),
    )
}

#[test]
fn bad_sample_files_are_named_errors() {
    let d = dir();
    let (sample, cp) = valid_files();
    let good = d.join("good.sample");
    std::fs::write(&good, &sample).unwrap();
    // The good one loads (and checks its state).
    Sample::load(&good).unwrap();
    let mut cases: Vec<(String, Vec<u8>, &str)> = vec![
        ("empty".into(), Vec::new(), "empty file"),
        (
            "text".into(),
            b"[particles]\ncount = 3\n".to_vec(),
            "bad magic",
        ),
        (
            "checkpoint".into(),
            cp.clone(),
            "checkpoint, not a grainfall sample",
        ),
    ];
    for k in [1, 3, 5, 9] {
        cases.push((
            format!("cut{k}"),
            sample[..sample.len() * k / 10].to_vec(),
            "truncated",
        ));
    }
    let mut v = sample.clone();
    v[grainfall::io::sample::MAGIC.len()] = 7;
    cases.push(("version".into(), v, "sample format version 7"));
    let mut flipped = sample.clone();
    let n = flipped.len();
    flipped[n - 100] ^= 1;
    cases.push(("flipped".into(), flipped, "checksum"));
    let mut padded = sample.clone();
    padded.extend_from_slice(b"junk");
    cases.push(("padded".into(), padded, "padded"));
    for (name, bytes, expect) in &cases {
        let path = d.join(format!("{name}.sample"));
        std::fs::write(&path, bytes).unwrap();
        let e = Sample::load(&path).err().unwrap().to_string();
        assert!(e.contains(expect), "{name}: {e}");
        let out = d.join(format!("run-{name}"));
        let (ok, err, _) = grainfall(&[
            "drop",
            "--sample",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        println!("{name}: {}", err.trim());
        assert!(!ok, "{name}: exit 0");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(
            err.contains(expect) && err.contains(path.to_str().unwrap()),
            "{name}: {err}"
        );
        assert!(
            !out.exists(),
            "{name}: the run folder was created before the error"
        );
    }
    let (ok, err, _) = grainfall(&[
        "drop",
        "--sample",
        "/nonexistent/x.sample",
        "--out",
        "/tmp/x",
    ]);
    assert!(
        !ok && err.contains("cannot read") && err.contains("/nonexistent/x.sample"),
        "{err}"
    );
}

#[test]
fn a_consistent_checksum_over_an_inconsistent_state_is_refused() {
    let sc = scenario();
    let (mut sim, _) = start_prepare(&sc.preparation_settings().unwrap()).unwrap();
    sim.contacts.pair_i = vec![0].into();
    sim.contacts.pair_j = vec![100_000].into();
    sim.contacts.pair_hist = vec![Default::default()].into();
    let (good, _) = valid_files();
    let mut s = Sample::from_bytes(&good, "good").unwrap();
    s.sim = sim;
    let e = Sample::from_bytes(&s.to_bytes().unwrap(), "bad.sample")
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("bad.sample") && e.contains("inconsistent state"),
        "{e}"
    );
}

#[test]
fn unwritable_outputs_and_bad_options_fail_before_work() {
    let d = dir();
    let (sample, _) = valid_files();
    let good = d.join("opts.sample");
    std::fs::write(&good, &sample).unwrap();
    let g = good.to_str().unwrap();
    let tiny = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tiny.toml");
    let out = d.join("opts-run");
    let o = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["drop", "--sample", g, "--out", "/dev/null/run"],
            "cannot create output folder",
        ),
        (
            &["run", tiny, "--out", "/dev/null/run"],
            "cannot create output folder",
        ),
        (
            &["prepare", tiny, "--out", "/dev/null/x.sample"],
            "cannot create output folder",
        ),
        (&["prepare", tiny, "--out", "/tmp"], "is a folder"),
        (
            &["drop", "--sample", g, "--out", o, "--beta", "-1"],
            "physics.beta",
        ),
        (
            &["drop", "--sample", g, "--out", o, "--h0-mm", "NaN"],
            "drop.h0_mm",
        ),
        (
            &["drop", "--sample", g, "--out", o, "--threads", "5000"],
            "physics.threads",
        ),
        (
            &["drop", "--sample", g, "--out", o, "--damping", "magic"],
            "--damping",
        ),
        (
            &["drop", "--sample", g, "--out", o, "--dt-fraction", "3"],
            "physics.dt_fraction",
        ),
        (
            &[
                "drop",
                "--sample",
                g,
                "--out",
                o,
                "--checkpoint-every-s",
                "-1",
            ],
            "checkpoint.every_wall_s",
        ),
        (
            &[
                "drop",
                "--sample",
                g,
                "--out",
                o,
                "--checkpoint-every-s",
                "inf",
            ],
            "checkpoint.every_wall_s",
        ),
        (
            &[
                "drop",
                "--sample",
                g,
                "--out",
                o,
                "--checkpoint-every-steps",
                "-3",
            ],
            "'-3'",
        ),
        (
            &["run", tiny, "--out", o, "--checkpoint-every-s", "nan"],
            "checkpoint.every_wall_s",
        ),
        (
            &["run", tiny, "--out", o, "--particles", "0"],
            "--particles",
        ),
    ];
    for (args, word) in cases {
        let (ok, err, secs) = grainfall(args);
        assert!(!ok, "{args:?}: exit 0");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.contains(word), "{args:?}: does not name {word}: {err}");
        assert!(secs < 5.0, "{args:?}: failed only after {secs} s");
    }
    assert!(
        !out.exists(),
        "a run folder was created by a rejected command"
    );
}

#[test]
fn a_run_does_not_start_over_an_interrupted_one() {
    let d = dir();
    let out = d.join("interrupted");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("checkpoint.bin"), b"GRAINFALL-CHECKPOINT\n").unwrap();
    let tiny = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tiny.toml");
    let (ok, err, _) = grainfall(&["run", tiny, "--out", out.to_str().unwrap()]);
    assert!(!ok && err.contains("--resume"), "{err}");
    let (ok, err, _) = grainfall(&["run", tiny, "--out", out.to_str().unwrap(), "--resume"]);
    assert!(
        !ok && err.contains("truncated") && !err.contains("panicked"),
        "{err}"
    );
}
