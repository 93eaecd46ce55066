//! A replicate sweep end to end: two seeds of a tiny sample (`tests/data/replicates.toml`, 4
//! short drops), results.csv with seed and replicate columns, summary.csv with the scatter,
//! figures with error bars, and a calibration that counts the scatter between packings.

use crate::common::{calibrate_against, grainfall};
use std::path::PathBuf;

fn table(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

#[test]
fn two_seeds_give_replicates_their_scatter_and_a_calibration_that_counts_it() {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("grainfall-replicates-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let (ok, log) = grainfall(&["sweep", "tests/data/replicates.toml", "--out", d]);
    assert!(ok, "{log}");
    assert!(dir.join("samples/C.sample").is_file() && dir.join("samples/C.r2.sample").is_file());

    let (h, rows) = table(&dir.join("results.csv"));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let (test, seed, rep, beta, hf) = (
        col("test"),
        col("seed"),
        col("replicate"),
        col("beta"),
        col("h_f_mm"),
    );
    let got: Vec<(&str, &str, &str)> = rows
        .iter()
        .map(|r| (r[test].as_str(), r[seed].as_str(), r[rep].as_str()))
        .collect();
    assert_eq!(
        got,
        [
            ("TC1a", "1", "1"),
            ("TC2a", "1", "1"),
            ("TC1a.r2", "2", "2"),
            ("TC2a.r2", "2", "2")
        ]
    );
    // Another seed, another packing: the heights differ.
    assert_ne!(rows[0][hf], rows[2][hf]);

    // summary.csv: per beta the mean and SD of the two runs, as computed from results.csv.
    let (sh, srows) = table(&dir.join("summary.csv"));
    assert_eq!(
        sh[..8],
        [
            "material",
            "beta",
            "h0_mm",
            "n",
            "h_f_mean_mm",
            "h_f_sd_mm",
            "h_f_min_mm",
            "h_f_max_mm"
        ]
    );
    assert_eq!(srows.len(), 2);
    for (k, s) in srows.iter().enumerate() {
        let a: f64 = rows[k][hf].parse().unwrap();
        let b: f64 = rows[k + 2][hf].parse().unwrap();
        assert_eq!(
            (s[1].as_str(), s[3].as_str()),
            (rows[k][beta].as_str(), "2")
        );
        let mean: f64 = s[4].parse().unwrap();
        let sd: f64 = s[5].parse().unwrap();
        assert!((mean - 0.5 * (a + b)).abs() < 1e-12, "{s:?}");
        assert!((sd - (a - b).abs() / 2f64.sqrt()).abs() < 1e-12, "{s:?}");
        assert_eq!(s[6].parse::<f64>().unwrap(), a.min(b));
    }

    // A single replicate's case, as a job array task: finished, nothing to run.
    let (ok, log) = grainfall(&[
        "sweep",
        "tests/data/replicates.toml",
        "--out",
        d,
        "--case",
        "TC2a.r2",
    ]);
    assert!(ok && log.contains("0 to run"), "{log}");

    // Calibration: the scatter between packings is measured and reported per height.
    let m: f64 = srows[0][4].parse().unwrap();
    let (_, j) = calibrate_against(
        &dir,
        "cal",
        &[("aluminium".into(), "15".into(), m.to_string())],
        0.2,
    );
    let mat = &j["materials"][0];
    assert_eq!(mat["replicates"], serde_json::json!([2, 2]), "{mat}");
    // Pooled over the two betas: sqrt of the mean of the two variances.
    let sds: Vec<f64> = srows.iter().map(|s| s[5].parse().unwrap()).collect();
    let pooled = ((sds[0].powi(2) + sds[1].powi(2)) / 2.0).sqrt();
    let got = mat["sim_sd_mm"][0].as_f64().unwrap();
    assert!((got - pooled).abs() < 1e-12, "{got} vs {pooled}");
    assert_eq!(mat["beta_low"], 0.01, "{mat}");

    // The h_f figures draw the replicates.
    let (ok, log) = grainfall(&["figures", d]);
    assert!(ok, "{log}");
    let svg = std::fs::read_to_string(dir.join("figures/hf_vs_beta_aluminium.svg")).unwrap();
    assert!(svg.contains("replicate means"), "no replicate caption");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn refinement_runs_rounds_within_its_budget_and_resumes() {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("grainfall-refine-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let d = dir.to_str().unwrap();
    // A measurement between the two betas' heights (about 37.2 and 37.6 mm at 15 mm).
    let meas = dir.join("measured.csv");
    std::fs::write(
        &meas,
        "material,h0_mm,h_f_mm,sd_mm\naluminium,15,37.4,0.05\n",
    )
    .unwrap();
    let args = [
        "calibrate",
        "--refine",
        "tests/data/replicates.toml",
        "--measured",
        meas.to_str().unwrap(),
        "--out",
        d,
        "--budget",
        "6",
        "--tolerance",
        "1.05",
    ];
    let (ok, log) = grainfall(&args);
    assert!(ok, "{log}");
    assert!(
        log.contains("round 1: 4 drops") && log.contains("round 2: 6 drops"),
        "{log}"
    );
    assert!(log.contains("stopped: budget spent"), "{log}");
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("refine.json")).unwrap()).unwrap();
    let rounds = state["rounds"].as_array().unwrap();
    assert_eq!(rounds.len(), 2, "{state}");
    let added = rounds[0]["added_betas"].as_array().unwrap().len()
        + rounds[0]["added_replicates"].as_u64().unwrap() as usize;
    assert!(added >= 1, "{state}");
    let cal: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("sweep/calibration/calibration.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(cal["refinement"].as_array().unwrap().len(), 2);
    // The report shows the path taken.
    let (ok, log) = grainfall(&["report", dir.join("sweep").to_str().unwrap()]);
    assert!(ok, "{log}");
    let html = std::fs::read_to_string(dir.join("sweep/report.html")).unwrap();
    assert!(html.contains("<h3>Refinement</h3>") && html.contains("stopped: budget spent"));
    // The same command again continues where it stopped: nothing is run twice.
    let (ok, log) = grainfall(&args);
    assert!(ok, "{log}");
    assert!(
        log.contains("continuing the refinement") && log.contains("0 to run"),
        "{log}"
    );
    let state2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("refine.json")).unwrap()).unwrap();
    assert_eq!(state2["rounds"].as_array().unwrap().len(), 2, "{state2}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn one_beta_at_two_frictions_is_two_points_in_the_tables_figures_and_report() {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("grainfall-frictions-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let (ok, log) = grainfall(&["sweep", "tests/data/frictions.toml", "--out", d]);
    assert!(ok, "{log}");
    // Each drop records its friction, in summary.json and in results.csv.
    let (h, rows) = table(&dir.join("results.csv"));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let got: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r[col("test")].as_str(), r[col("friction")].as_str()))
        .collect();
    assert_eq!(
        got,
        [
            ("TC1a", "0.1"),
            ("TC2a", "0.4"),
            ("TC1a.r2", "0.1"),
            ("TC2a.r2", "0.4")
        ]
    );
    let j: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("cases/TC2a.r2/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(j["friction"], 0.4, "{j}");
    // summary.csv: two points of two replicates each, their means those of their own runs.
    let (sh, srows) = table(&dir.join("summary.csv"));
    let scol = |name: &str| sh.iter().position(|c| c == name).unwrap();
    assert_eq!(srows.len(), 2, "{srows:?}");
    let hf = col("h_f_mm");
    for (k, s) in srows.iter().enumerate() {
        assert_eq!(
            (s[scol("friction")].as_str(), s[scol("n")].as_str()),
            (["0.1", "0.4"][k], "2")
        );
        let a: f64 = rows[k][hf].parse().unwrap();
        let b: f64 = rows[k + 2][hf].parse().unwrap();
        let mean: f64 = s[scol("h_f_mean_mm")].parse().unwrap();
        assert!((mean - 0.5 * (a + b)).abs() < 1e-12, "{s:?}");
    }
    // The figures draw a line per point, named by its friction; the report lists the points
    // and the friction of every drop.
    let (ok, log) = grainfall(&["report", d]);
    assert!(ok, "{log}");
    let svg = std::fs::read_to_string(dir.join("figures/hf_vs_h0_aluminium.svg")).unwrap();
    for label in ["beta = 0.02, friction = 0.1", "beta = 0.02, friction = 0.4"] {
        assert!(svg.contains(label), "no line '{label}'");
    }
    let svg = std::fs::read_to_string(dir.join("figures/hf_vs_beta_aluminium.svg")).unwrap();
    assert!(
        svg.contains("h0 = 15 mm, friction = 0.4"),
        "no line per friction"
    );
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(
        html.contains("1 = beta 0.02, friction 0.1; 2 = beta 0.02, friction 0.4"),
        "no design points in the report"
    );
    assert!(html.contains("<th>friction</th>"), "no friction column");
    let _ = std::fs::remove_dir_all(&dir);
}
