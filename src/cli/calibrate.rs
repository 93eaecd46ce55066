//! `grainfall calibrate`: the damping ratios that reproduce measured final heights.

use anyhow::{anyhow, Context, Result};
use clap::Args;
use grainfall::analysis::calibrate::{calibrate_with, Options, Verdict, DEFAULT_CONFIDENCE};
use grainfall::io::plot::{self, Plot, Series, Style};
use grainfall::io::results::{read_measured, read_results};
use std::path::PathBuf;

/// `grainfall calibrate`.
#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Measured final heights: CSV with the header material,h0_mm,h_f_mm,sd_mm (one row per
    /// drop height, or one per repeat with sd_mm empty).
    #[arg(long)]
    measured: PathBuf,
    /// results.csv of a sweep (from `grainfall sweep` or `grainfall collect`).
    #[arg(long)]
    results: PathBuf,
    /// Folder for calibration.json and the misfit plots (default: calibration/ beside the
    /// results file).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Confidence of the interval on beta (0 < c < 1; default 0.6827: chi² <= chi²_min + 1).
    #[arg(long, allow_negative_numbers = true, default_value_t = DEFAULT_CONFIDENCE)]
    confidence: f64,
}

/// Runs `grainfall calibrate`.
pub fn calibrate_cmd(a: CalibrateArgs) -> Result<()> {
    let measured = read_measured(&a.measured)?;
    let results = read_results(&a.results)?;
    grainfall::analysis::calibrate::delta_chi2(a.confidence)
        .map_err(|e| anyhow!("--confidence: {e}"))?;
    let cals = calibrate_with(
        &results,
        &measured,
        Options {
            confidence: a.confidence,
        },
    )?;
    let out = a.out.clone().unwrap_or_else(|| {
        a.results
            .parent()
            .map(|p| p.join("calibration"))
            .unwrap_or_else(|| PathBuf::from("calibration"))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    for c in &cals {
        println!("{}", c.message);
        println!(
            "  {:>10} {:>10} {:>10} {:>12}",
            "beta", "runs", "chi2", "all within SD"
        );
        for ((b, x), n) in c.betas.iter().zip(&c.chi2).zip(&c.replicates) {
            println!(
                "  {:>10} {:>10} {:>10.3} {:>12}",
                b,
                n,
                x,
                if c.consistent_betas.contains(b) {
                    "yes"
                } else {
                    "no"
                }
            );
        }
        let curve = Series {
            label: "interpolated chi²".into(),
            points: c.curve.clone(),
        };
        let sim = Series {
            label: "simulated betas".into(),
            points: c
                .betas
                .iter()
                .copied()
                .zip(c.chi2.iter().copied())
                .collect(),
        };
        let title = format!(
            "{}: misfit against beta (best {:.4}, interval {:.4} … {:.4})",
            c.material, c.beta_best, c.beta_low, c.beta_high
        );
        let ylog = c.curve.iter().all(|p| p.1 > 0.0);
        let p = Plot {
            title: &title,
            x_label: "damping ratio beta",
            y_label: "chi² = sum ((h_f sim - h_f measured) / SD)²",
            series: &[curve, sim],
            style: Style::LinePoints,
            y_log: ylog,
            x_log: c.betas.len() > 1 && c.betas[0] > 0.0,
            ..Default::default()
        };
        plot::save(&p, &out.join(format!("misfit_{}", c.material))).map_err(|e| anyhow!("{e}"))?;
    }
    let json = serde_json::json!({
        "measured": a.measured.display().to_string(),
        "results": a.results.display().to_string(),
        "materials": cals.iter().map(|c| serde_json::json!({
            "material": c.material,
            "beta_best": c.beta_best,
            "beta_low": c.beta_low,
            "beta_high": c.beta_high,
            "chi2_min": c.chi2_min,
            "confidence": c.confidence,
            "delta_chi2": c.delta_chi2,
            "sim_sd_mm": c.sim_sd_mm,
            "replicates": c.replicates,
            "consistent_betas": c.consistent_betas,
            "matching_range": c.matching_range,
            "verdict": c.verdict,
            "h0_mm": c.h0_mm,
            "betas": c.betas,
            "chi2": c.chi2,
            "message": c.message,
        })).collect::<Vec<_>>(),
    });
    let path = out.join("calibration.json");
    grainfall::io::write_atomically(&path, |w| {
        w.write_all(serde_json::to_string_pretty(&json)?.as_bytes())
    })?;
    eprintln!(
        "wrote {} and misfit plots in {}",
        path.display(),
        out.display()
    );
    if cals.iter().any(|c| c.verdict == Verdict::NoFit) {
        eprintln!(
            "note: for at least one material no simulated beta fits the measurements (see above)"
        );
    }
    Ok(())
}
