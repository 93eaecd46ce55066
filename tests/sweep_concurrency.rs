//! Job arrays: `grainfall sweep --case` tasks started at once into one shared folder. One
//! task prepares the sample while the others wait, every case runs once, a task killed while
//! holding the preparation lock or a case's claim is taken over after the (shortened) stale
//! timeout and its work continued from its checkpoint, and the results are bit-identical to a
//! sequential sweep's. The sweep is `tests/data/concurrency.toml` (120 spheres, 6 short drops)
//! so that all of this takes seconds.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const SWEEP: &str = "tests/data/concurrency.toml";
/// The stale timeout of these tests, seconds (300 by default). A live holder whose heartbeat
/// (a quarter of this) is held up for longer loses its lock by design; 3 s leaves room for a
/// loaded 2-core machine.
const STALE_S: &str = "3";

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainfall-conc-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn grainfall() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_grainfall"));
    c.env("GRAINFALL_LOCK_STALE_S", STALE_S)
        .env("GRAINFALL_LOG_CHECKPOINTS", "1");
    c
}

fn run(args: &[&str]) -> (bool, String) {
    let out = grainfall().args(args).output().expect("grainfall runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

/// Starts `grainfall sweep SWEEP --out dir --case case [extra]`, its output to `log`.
fn task(dir: &Path, case: &str, extra: &[&str], log: &Path) -> Child {
    let f = std::fs::File::create(log).unwrap();
    grainfall()
        .args([
            "sweep",
            SWEEP,
            "--out",
            dir.to_str().unwrap(),
            "--case",
            case,
        ])
        .args(extra)
        .stdin(Stdio::null())
        .stdout(f.try_clone().unwrap())
        .stderr(f)
        .spawn()
        .unwrap()
}

/// results.csv without the wall-clock column (everything else must match to the bit: the
/// values are written as the shortest decimal that reads back as the same f64).
fn results(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header[4..7],
        ["h_f_mm", "h_f_surface_mm", "packing_fraction"]
    );
    assert_eq!(header[10..12], ["steps", "wall_clock_s"]);
    lines
        .map(|l| l.split(',').take(11).collect::<Vec<_>>().join(","))
        .collect()
}

/// The sequential sweep's results, computed once for all tests.
fn reference() -> &'static [String] {
    static REF: OnceLock<Vec<String>> = OnceLock::new();
    REF.get_or_init(|| {
        let dir = temp_dir("sequential");
        let (ok, log) = run(&[
            "sweep",
            SWEEP,
            "--out",
            dir.to_str().unwrap(),
            "--jobs",
            "1",
        ]);
        assert!(ok, "{log}");
        let r = results(&dir);
        assert_eq!(r.len(), 6, "{r:?}");
        let _ = std::fs::remove_dir_all(&dir);
        r
    })
}

fn wait_for(what: &str, limit_s: u64, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(
            t0.elapsed().as_secs() < limit_s,
            "waited {limit_s} s for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_default()
}

/// Rewrites the lock at `p` as if its holder ran on another machine: a dead holder there is
/// found only by its heartbeat's stopping (on this host its missing process would give it away
/// at once), which is what these tests exercise.
fn move_holder_elsewhere(p: &Path) {
    let mut v: serde_json::Value = serde_json::from_str(&read(p)).unwrap();
    v["host"] = "another-node".into();
    std::fs::write(p, v.to_string()).unwrap();
}

#[test]
fn six_tasks_started_at_once_all_succeed_and_match_a_sequential_sweep() {
    let expected = reference();
    let dir = temp_dir("six");
    let mut kids: Vec<(String, Child, PathBuf)> = (0..6)
        .map(|k| {
            let log = dir.with_extension(format!("task{k}.log"));
            let c = task(&dir, &k.to_string(), &[], &log);
            (k.to_string(), c, log)
        })
        .collect();
    let mut preparers = 0;
    for (k, c, log) in &mut kids {
        let st = c.wait().unwrap();
        let text = read(log);
        assert!(st.success(), "task {k} failed:\n{text}");
        preparers += text.contains("prepared sample C") as usize;
        if !text.contains("prepared sample C") {
            assert!(
                text.contains("sample C: in progress elsewhere (host"),
                "{text}"
            );
        }
        let _ = std::fs::remove_file(log);
    }
    assert_eq!(preparers, 1, "the sample was prepared {preparers} times");
    // The task that found every case finished wrote the table; collect writes the same.
    assert_eq!(results(&dir), expected);
    let (ok, log) = run(&["collect", dir.to_str().unwrap()]);
    assert!(ok && log.contains("6 finished case(s) of 6"), "{log}");
    assert_eq!(results(&dir), expected);
    let left: Vec<_> = std::fs::read_dir(dir.join("cases"))
        .unwrap()
        .chain(std::fs::read_dir(dir.join("samples")).unwrap())
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.contains("lock") || n.contains("partial") || n.contains("checkpoint"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn killed_lock_holders_are_taken_over_after_the_timeout_and_the_sweep_finishes_the_same() {
    let expected = reference();
    let dir = temp_dir("killed");
    let d = dir.to_str().unwrap();
    let log_of = |tag: &str| dir.with_extension(format!("{tag}.log"));

    // A task preparing the sample, killed (SIGKILL) once its preparation has checkpointed
    // past its start.
    let prep_log = dir.join("logs/prepare-C.log");
    let lock = dir.join("samples/C.sample.lock");
    let mut a = task(&dir, "0", &["--checkpoint-every-s", "0.2"], &log_of("a"));
    wait_for("a checkpoint inside the preparation", 60, || {
        read(&prep_log).matches("checkpoint at step").count() >= 2
    });
    a.kill().unwrap();
    a.wait().unwrap();
    assert!(lock.is_file(), "the killed task's lock is gone");
    move_holder_elsewhere(&lock);

    // Six tasks at once: they wait for the dead holder, one takes over after the timeout and
    // continues its checkpoint. Meanwhile collect reports what is missing and exits 0.
    let t0 = Instant::now();
    let mut kids: Vec<(Child, PathBuf)> = (0..6)
        .map(|k| {
            let log = log_of(&format!("task{k}"));
            (task(&dir, &k.to_string(), &[], &log), log)
        })
        .collect();
    let (ok, log) = run(&["collect", d]);
    assert!(ok, "{log}");
    assert!(log.contains("0 finished case(s) of 6"), "{log}");
    assert!(
        log.contains("sample C: being prepared (host another-node"),
        "{log}"
    );
    assert!(log.contains("not started (6): TC1a, TC1b"), "{log}");
    let mut takeovers = 0;
    for (c, log) in &mut kids {
        let st = c.wait().unwrap();
        let text = read(log);
        assert!(st.success(), "a task failed:\n{text}");
        takeovers += text.contains("sample C: the lock of host another-node") as usize;
    }
    assert_eq!(
        takeovers, 1,
        "the stale lock was taken over {takeovers} times"
    );
    assert!(t0.elapsed() >= Duration::from_secs(3));
    let prep = read(&prep_log);
    let resumed = prep
        .lines()
        .find_map(|l| l.strip_prefix("resuming from "))
        .unwrap_or_else(|| panic!("the preparation started again:\n{prep}"));
    let step: u64 = resumed.rsplit(' ').next().unwrap().parse().unwrap();
    assert!(step > 0, "{resumed}");
    assert_eq!(results(&dir), expected);

    // A task killed while running a case (holding its claim): collect shows it in progress,
    // and a task given the same case takes it over after the timeout and continues from the
    // case's checkpoint.
    std::fs::remove_dir_all(dir.join("cases/TC2a")).unwrap();
    let case_log = dir.join("logs/TC2a.log");
    let claim = dir.join("cases/TC2a.partial/claim.lock");
    let mut b = task(&dir, "TC2a", &["--checkpoint-every-s", "0.2"], &log_of("b"));
    wait_for("a checkpoint inside the case", 60, || {
        read(&case_log).matches("checkpoint at step").count() >= 2
    });
    let (ok, log) = run(&["collect", d]);
    assert!(ok && log.contains("5 finished case(s) of 6"), "{log}");
    assert!(log.contains("in progress (1): TC2a (host"), "{log}");
    b.kill().unwrap();
    b.wait().unwrap();
    move_holder_elsewhere(&claim);
    let (ok, log) = run(&["sweep", SWEEP, "--out", d, "--case", "TC2a"]);
    assert!(ok, "{log}");
    assert!(
        log.contains("case TC2a: in progress elsewhere (host another-node"),
        "{log}"
    );
    assert!(
        log.contains("case TC2a: the lock of host another-node"),
        "{log}"
    );
    assert!(
        read(&case_log).contains("resuming from"),
        "{}",
        read(&case_log)
    );
    assert!(
        log.contains("wrote"),
        "the last task did not write the table: {log}"
    );
    assert_eq!(results(&dir), expected);
    assert!(!dir.join("cases/TC2a/claim.lock").exists());
    for tag in [
        "a", "b", "task0", "task1", "task2", "task3", "task4", "task5",
    ] {
        let _ = std::fs::remove_file(log_of(tag));
    }
    let _ = std::fs::remove_dir_all(&dir);
}
