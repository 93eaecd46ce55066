//! `grainfall calibrate --params` through the command line: bad input refused before any drop
//! runs, and a small calibration with real drops (the tiny sample, the friction alone, six
//! drops) that writes posterior.json with exactly its keys, the corner plot and the fits, and
//! continues from its folder without dropping again.

use crate::common::grainfall;
use std::path::PathBuf;

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainfall-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SWEEP: &str = "tests/data/calib_friction.toml";

#[test]
fn bad_input_is_refused_before_any_drop() {
    let dir = temp_dir("posterior-bad");
    let measured = dir.join("m.csv");
    std::fs::write(
        &measured,
        "material,h0_mm,h_f_mm,sd_mm\naluminium,15,20.0,0.5\n",
    )
    .unwrap();
    let no_sd = dir.join("no-sd.csv");
    std::fs::write(
        &no_sd,
        "material,h0_mm,h_f_mm,sd_mm,packing_fraction,packing_fraction_sd\naluminium,15,20.0,0.5,0.58,\n",
    )
    .unwrap();
    let m = measured.to_str().unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    for (args, want) in [
        (
            vec!["--params", "beta,stiffness", "--prior", "beta=log:0.001:0.01"],
            "'stiffness' is not a parameter of the contact model (allowed: beta, friction, rolling_friction)",
        ),
        (
            vec!["--params", "rolling_friction", "--prior", "rolling_friction=0:0.2"],
            "physics.rolling = \"none\"",
        ),
        (vec!["--params", "beta,friction", "--prior", "beta=log:0.001:0.01"], "--params friction: no --prior"),
        (
            vec!["--params", "friction", "--prior", "friction=0.1:0.5", "--measured", no_sd.to_str().unwrap()],
            "no-sd.csv:2: packing_fraction_sd: empty: the measured packing_fraction has no SD",
        ),
        (
            vec!["--params", "friction", "--prior", "friction=0.5:0.1"],
            "allowed: 0 <= lo < hi",
        ),
        (
            vec!["--params", "friction", "--prior", "friction=0.1:0.5", "--budget", "2"],
            "allowed: --budget >= 3",
        ),
    ] {
        let mut all = vec!["calibrate", "--refine", SWEEP, "--out", o];
        if !args.contains(&"--measured") {
            all.extend(["--measured", m]);
        }
        all.extend(args.iter().copied());
        let (ok, log) = grainfall(&all);
        assert!(!ok, "{all:?} succeeded:\n{log}");
        assert!(log.contains(want), "{all:?}: wanted '{want}' in:\n{log}");
        assert!(!log.contains("panicked"), "{log}");
        // Nothing was dropped.
        assert!(!out.join("sweep").join("cases").exists(), "{all:?}: {log}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_small_calibration_writes_its_posterior_and_resumes_without_dropping_again() {
    let dir = temp_dir("posterior-run");
    let measured = dir.join("m.csv");
    // A made-up measurement with a wide SD: the test is of the outputs, not of a value.
    std::fs::write(
        &measured,
        "material,h0_mm,h_f_mm,sd_mm\naluminium,15,21.0,3.0\n",
    )
    .unwrap();
    let out = dir.join("out");
    let args = [
        "calibrate",
        "--params",
        "friction",
        "--prior",
        "friction=0.1:0.5",
        "--refine",
        SWEEP,
        "--measured",
        measured.to_str().unwrap(),
        "--budget",
        "6",
        "--jobs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ];
    let (ok, log) = grainfall(&args);
    assert!(ok, "{log}");
    let text = std::fs::read_to_string(out.join("posterior.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        ["converged", "correlation", "drops", "parameters", "samples"]
    );
    assert_eq!(v["drops"], 6);
    let f = &v["parameters"]["friction"];
    let keys: Vec<&str> = f.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(keys, ["ci68", "ci95", "mean", "sd"]);
    let (lo68, hi68) = (
        f["ci68"][0].as_f64().unwrap(),
        f["ci68"][1].as_f64().unwrap(),
    );
    let (lo95, hi95) = (
        f["ci95"][0].as_f64().unwrap(),
        f["ci95"][1].as_f64().unwrap(),
    );
    assert!(
        0.1 <= lo95 && lo95 < lo68 && lo68 < hi68 && hi68 < hi95 && hi95 <= 0.5,
        "{f}"
    );
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 6);
    let total: f64 = samples.iter().map(|s| s["weight"].as_f64().unwrap()).sum();
    assert!((total - 1.0).abs() < 1e-9, "{total}");
    assert_eq!(v["correlation"], serde_json::json!([[1.0]]));
    for stem in ["corner", "fit_h_f_mm_aluminium"] {
        let png = std::fs::read(out.join(format!("{stem}.png"))).unwrap();
        assert!(
            png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 1000,
            "{stem}"
        );
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.trim_end().ends_with("</svg>"), "{stem}");
    }
    // The sweep's design points: one beta, a friction each.
    let sweep = std::fs::read_to_string(out.join("sweep").join("sweep.toml")).unwrap();
    assert!(sweep.contains("frictions = ["), "{sweep}");

    // The same command again continues from the folder: nothing is dropped again and the
    // posterior is the same.
    let (ok, log) = grainfall(&args);
    assert!(ok, "{log}");
    assert!(log.contains("6 finished already, 0 to run"), "{log}");
    assert_eq!(
        std::fs::read_to_string(out.join("posterior.json")).unwrap(),
        text
    );

    // The report of its sweep: the posterior's section with the corner plot, the design
    // points by friction, and the figures against beta with each point unjoined (six points,
    // each at a friction of its own, are no line).
    let sw = out.join("sweep");
    let (ok, log) = grainfall(&["report", sw.to_str().unwrap()]);
    assert!(ok, "{log}");
    let html = std::fs::read_to_string(sw.join("report.html")).unwrap();
    for want in [
        "id=\"posterior\"",
        "alt=\"corner",
        "design points (case number)",
        "<th>friction</th>",
    ] {
        assert!(html.contains(want), "the report has no '{want}'");
    }
    let svg = std::fs::read_to_string(sw.join("figures/hf_vs_beta_aluminium.svg")).unwrap();
    assert!(
        svg.contains("h0 = 15 mm (each point at its own friction)"),
        "the points are joined"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
