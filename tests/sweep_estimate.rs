//! `scripts/paper_sweep_estimate.py`, issue 30's estimate of the paper's 80 drops under
//! `sweep --jobs 2`: its arithmetic against a hand count from the study's committed results.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A drop's summary.json as `grainfall drop` writes it, with only what the script reads.
fn summary(dir: &Path, name: &str, beta: f64, steps: u64, wall_clock_s: f64) -> PathBuf {
    let p = dir.join(format!("{name}.json"));
    let d = serde_json::json!({
        "test": name, "material": "aluminium", "beta": beta, "h0_mm": 225.0,
        "steps": steps, "particles": 6000, "wall_clock_s": wall_clock_s,
    });
    std::fs::write(&p, d.to_string()).unwrap();
    p
}

fn estimate(args: &[&Path]) -> (bool, String) {
    estimate_with(&root().join("scripts/paper_sweep_estimate.py"), args)
}

fn estimate_with(script: &Path, args: &[&Path]) -> (bool, String) {
    let out = Command::new("python3")
        .arg(script)
        .args(args)
        .output()
        .expect("python3 runs (the Python package's tests need it too)");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    (out.status.success(), text)
}

/// The hours the script prints on its last line.
fn hours(text: &str) -> f64 {
    let last = text.lines().last().unwrap();
    let h = last.split(" h on two cores").next().unwrap();
    h.rsplit(", ")
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|_| panic!("{last}"))
}

#[test]
fn the_estimate_takes_the_study_s_own_steps_at_the_measured_rates() {
    // The 80 named tests are the first replicates of the committed results; their steps are
    // counted here independently of the script.
    let csv = std::fs::read_to_string(root().join("docs/paper-study/results.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (steps_at, rep_at, beta_at) = (col("steps"), col("replicate"), col("beta"));
    let mut named = 0;
    // (core seconds) at 3.0e7 particle-steps/s for beta below 0.002 and 6.0e7 from it: the
    // script interpolates linearly between the rates of the two betas it is given, here 0.001
    // and 0.002 (and holds the end values beyond them), so these two rates give exactly the
    // rate of each beta of the study except 0.0005 (held at 0.001's) and 0.003, 0.005 (held
    // at 0.002's).
    let mut core_s = 0.0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        if f[rep_at] != "1" {
            continue;
        }
        named += 1;
        let steps: f64 = f[steps_at].parse().unwrap();
        let beta: f64 = f[beta_at].parse().unwrap();
        core_s += steps * 6000.0 / if beta < 0.002 { 3.0e7 } else { 6.0e7 };
    }
    assert_eq!(named, 80);
    let want_h = core_s / 2.0 / 3600.0;
    let dir = std::env::temp_dir().join(format!("grainfall-sweep-estimate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // 500,000 steps of 6000 spheres: 3.0e7 in 100 s, 6.0e7 in 50 s.
    let a = summary(dir.as_path(), "TA2a", 0.001, 500_000, 100.0);
    let b = summary(dir.as_path(), "TA3a", 0.002, 500_000, 50.0);
    let (ok, text) = estimate(&[&a, &b]);
    assert!(ok, "{text}");
    assert!(text.contains("steps: the study's own"), "{text}");
    let got = hours(&text);
    // The script prints two decimals.
    assert!(
        (got - want_h).abs() <= 0.005 + 1e-12,
        "{got} h against {want_h} h:\n{text}"
    );

    // Without the study's results (a copy of the script where there are none beside it) it
    // falls back on its step rule, 1.7% fewer steps in all, and says so.
    let alone = dir.as_path().join("scripts");
    std::fs::create_dir(&alone).unwrap();
    let copy = alone.join("paper_sweep_estimate.py");
    std::fs::copy(root().join("scripts/paper_sweep_estimate.py"), &copy).unwrap();
    let (ok, text) = estimate_with(&copy, &[&a, &b]);
    assert!(ok, "{text}");
    assert!(text.contains("steps: the step rule"), "{text}");
    let rule_h = hours(&text);
    assert!(
        rule_h < got && rule_h > 0.95 * got,
        "{rule_h} h against {got} h:\n{text}"
    );

    // A results file named but missing, or one that is not a study's, is an error naming it.
    let missing = dir.as_path().join("nothing.csv");
    let (ok, text) = estimate(&[Path::new("--results"), &missing, &a, &b]);
    assert!(!ok && text.contains("nothing.csv: no such file"), "{text}");
    let not_results = root().join("docs/paper-study/summary.csv");
    let (ok, text) = estimate(&[Path::new("--results"), &not_results, &a, &b]);
    assert!(!ok && text.contains("not a study's results.csv"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}
