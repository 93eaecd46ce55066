//! Issue 26's done-when at a tiny size: a sample of two named materials from a sieve table, in
//! a box of a third material, prepares, drops, is swept and calibrated like the paper's
//! samples (tests/data/mix-sweep.toml: 80 spheres, 2 betas x 2 heights, the paper's damping).

use crate::common::{calibrate_against, grainfall};
use grainfall::io::sample::Sample;
use grainfall::walls::WallMaterial;
use std::path::PathBuf;

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainfall-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `results.csv` as (material, beta, h0_mm, h_f_mm, reached_target) rows.
fn results(dir: &std::path::Path) -> Vec<(String, String, String, f64, String)> {
    let text = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (m, b, h0, hf, ok) = (
        col("material"),
        col("beta"),
        col("h0_mm"),
        col("h_f_mm"),
        col("reached_target"),
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[m].to_string(),
                f[b].to_string(),
                f[h0].to_string(),
                f[hf].parse().unwrap(),
                f[ok].to_string(),
            )
        })
        .collect()
}

#[test]
fn a_two_material_sieve_sample_in_a_box_of_its_own_is_swept_and_calibrated() {
    let dir = temp_dir("sweep-mixture");
    let d = dir.to_str().unwrap();
    let (ok, log) = grainfall(&["sweep", "tests/data/mix-sweep.toml", "--out", d]);
    assert!(ok, "{log}");
    let rows = results(&dir);
    assert_eq!(rows.len(), 4, "{rows:?}");
    for r in &rows {
        // Both materials name the mixture, so that measured heights of it are matched to it.
        assert_eq!(r.0, "al+glass", "{r:?}");
        assert_eq!(r.4, "true", "{r:?} did not settle");
        // 80 spheres of 6-9 mm on 36 x 36 mm: about three layers of 7 mm.
        assert!(r.3 > 14.0 && r.3 < 35.0, "{r:?}");
    }
    // The prepared sample: the spheres of both materials, the walls of the third.
    let s = Sample::load(&dir.join("samples/X.sample")).unwrap();
    let names: Vec<&str> = s.sim.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["al", "glass", "box"]);
    for k in [0u16, 1] {
        assert!(s.sim.particles.material.contains(&k), "no sphere of {k}");
    }
    assert!(!s.sim.particles.material.contains(&2));
    assert!(s
        .sim
        .walls
        .walls
        .iter()
        .all(|w| w.material == WallMaterial::Material(2)));

    // Synthetic measurements: the beta = 0.01 drops' heights (sd 0.2 mm) pick out beta 0.01.
    let measured: Vec<(String, String, String)> = rows
        .iter()
        .filter(|r| r.1 == "0.01")
        .map(|r| (r.0.clone(), r.2.clone(), r.3.to_string()))
        .collect();
    let (_, j) = calibrate_against(&dir, "calibration", &measured, 0.2);
    let m = &j["materials"][0];
    assert_eq!(m["material"], "al+glass");
    assert_eq!(m["consistent_betas"], serde_json::json!([0.01]), "{m}");
    let (lo, hi) = (
        m["beta_low"].as_f64().unwrap(),
        m["beta_high"].as_f64().unwrap(),
    );
    assert!(lo <= 0.01 && 0.01 <= hi, "{m}");
    let _ = std::fs::remove_dir_all(&dir);
}
