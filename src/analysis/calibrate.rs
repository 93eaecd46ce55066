//! Calibration of the damping ratio beta against measured final sample heights (the paper's
//! method, spec section 7), plus a least-squares best estimate.
//!
//! For each material the measurements give, per drop height h0, a mean final height m and its
//! standard deviation s. A simulated beta is *consistent* when its h_f lies within m ± s at every
//! measured h0 (the paper's test). The best estimate minimises the misfit
//! chi²(beta) = sum over h0 of ((h_f(beta, h0) - m) / s)², with h_f interpolated piecewise
//! linearly in log beta between the simulated betas, and its interval is where
//! chi² <= chi²_min + 1 (one fitted parameter: about 68%).

use crate::error::{Error, Result};
use crate::io::results::{Measured, ResultRow};
use serde::Serialize;

/// Points of the beta grid on which the interpolated misfit is evaluated.
const GRID: usize = 2001;

/// What the calibration of one material concluded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// At least one simulated beta matches every measured height.
    Fits,
    /// No simulated beta matches, but betas between two simulated ones would: simulate them.
    TooCoarse,
    /// No beta in the simulated range brings every height within its SD.
    NoFit,
}

/// The calibration of one material.
#[derive(Clone, Debug, Serialize)]
pub struct Calibration {
    /// Material name.
    pub material: String,
    /// Drop heights measured and simulated, mm.
    pub h0_mm: Vec<f64>,
    /// Simulated betas used (those simulated at every measured height), ascending.
    pub betas: Vec<f64>,
    /// Misfit chi² of each simulated beta.
    pub chi2: Vec<f64>,
    /// Simulated betas whose h_f lies within the measured mean ± SD at every height.
    pub consistent_betas: Vec<f64>,
    /// Least-squares best beta (on the interpolated curve).
    pub beta_best: f64,
    /// Lower end of the interval chi² <= chi²_min + 1.
    pub beta_low: f64,
    /// Upper end of that interval.
    pub beta_high: f64,
    /// Smallest chi² (interpolated).
    pub chi2_min: f64,
    /// Betas where the interpolated h_f matches every height within its SD: [low, high], if any.
    pub matching_range: Option<[f64; 2]>,
    /// The conclusion.
    pub verdict: Verdict,
    /// Plain-language statement of the result and its caveats.
    pub message: String,
    /// Interpolated misfit curve: (beta, chi²), for the plot.
    pub curve: Vec<(f64, f64)>,
}

/// Calibrates every material of `measured` against `results`.
pub fn calibrate(results: &[ResultRow], measured: &[Measured]) -> Result<Vec<Calibration>> {
    let mut materials: Vec<&str> = Vec::new();
    for m in measured {
        if !materials.contains(&m.material.as_str()) {
            materials.push(&m.material);
        }
    }
    materials
        .iter()
        .map(|mat| calibrate_material(results, measured, mat))
        .collect()
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300)
}

/// Calibrates one material.
pub fn calibrate_material(
    results: &[ResultRow],
    measured: &[Measured],
    material: &str,
) -> Result<Calibration> {
    let meas: Vec<&Measured> = measured.iter().filter(|m| m.material == material).collect();
    let rows: Vec<&ResultRow> = results.iter().filter(|r| r.material == material).collect();
    if rows.is_empty() {
        return Err(Error::Other(format!(
            "no simulated results for material '{material}' (the results hold: {})",
            distinct(results.iter().map(|r| r.material.clone())).join(", ")
        )));
    }
    let mut betas: Vec<f64> = Vec::new();
    for r in &rows {
        if !betas.iter().any(|&b| same(b, r.beta)) {
            betas.push(r.beta);
        }
    }
    betas.sort_by(f64::total_cmp);
    // h_f per (beta, measured height); a beta missing any measured height is left out.
    let lookup = |b: f64, h: f64| -> Option<f64> {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| same(r.beta, b) && same(r.h0_mm, h))
            .map(|r| r.h_f_mm)
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let mut table: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut skipped = Vec::new();
    for &b in &betas {
        let hs: Option<Vec<f64>> = meas.iter().map(|m| lookup(b, m.h0_mm)).collect();
        match hs {
            Some(v) => table.push((b, v)),
            None => skipped.push(b),
        }
    }
    if table.is_empty() {
        return Err(Error::Other(format!(
            "{material}: no simulated beta covers every measured drop height ({} mm); simulated heights: {} mm",
            meas.iter().map(|m| format!("{}", m.h0_mm)).collect::<Vec<_>>().join(", "),
            distinct(rows.iter().map(|r| format!("{}", r.h0_mm))).join(", ")
        )));
    }
    let chi2_of = |hf: &[f64]| -> f64 {
        hf.iter()
            .zip(&meas)
            .map(|(h, m)| ((h - m.h_f_mm) / m.sd_mm).powi(2))
            .sum()
    };
    let within = |hf: &[f64]| -> bool {
        hf.iter()
            .zip(&meas)
            .all(|(h, m)| (h - m.h_f_mm).abs() <= m.sd_mm)
    };
    let sim_betas: Vec<f64> = table.iter().map(|t| t.0).collect();
    let chi2: Vec<f64> = table.iter().map(|t| chi2_of(&t.1)).collect();
    let consistent_betas: Vec<f64> = table.iter().filter(|t| within(&t.1)).map(|t| t.0).collect();

    // Interpolated misfit on a grid, in log beta where every beta is positive.
    let (lo, hi) = (sim_betas[0], *sim_betas.last().unwrap());
    let log = lo > 0.0;
    let coord = |b: f64| if log { b.ln() } else { b };
    let uncoord = |x: f64| if log { x.exp() } else { x };
    let interp = |b: f64| -> Vec<f64> {
        let x = coord(b);
        let k = sim_betas
            .windows(2)
            .position(|w| b <= w[1])
            .unwrap_or(0)
            .min(sim_betas.len().saturating_sub(2));
        if sim_betas.len() == 1 {
            return table[0].1.clone();
        }
        let (x0, x1) = (coord(sim_betas[k]), coord(sim_betas[k + 1]));
        let f = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
        table[k]
            .1
            .iter()
            .zip(&table[k + 1].1)
            .map(|(a, c)| a + f * (c - a))
            .collect()
    };
    let grid: Vec<f64> = if sim_betas.len() == 1 {
        vec![lo]
    } else {
        (0..GRID)
            .map(|i| uncoord(coord(lo) + (coord(hi) - coord(lo)) * i as f64 / (GRID - 1) as f64))
            .collect()
    };
    let curve: Vec<(f64, f64)> = grid.iter().map(|&b| (b, chi2_of(&interp(b)))).collect();
    let (kbest, &(beta_best, chi2_min)) = curve
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .expect("grid is not empty");
    let mut kl = kbest;
    while kl > 0 && curve[kl - 1].1 <= chi2_min + 1.0 {
        kl -= 1;
    }
    let mut kh = kbest;
    while kh + 1 < curve.len() && curve[kh + 1].1 <= chi2_min + 1.0 {
        kh += 1;
    }
    let (beta_low, beta_high) = (curve[kl].0, curve[kh].0);
    let matching: Vec<f64> = grid
        .iter()
        .copied()
        .filter(|&b| within(&interp(b)))
        .collect();
    let matching_range = (!matching.is_empty()).then(|| [matching[0], *matching.last().unwrap()]);

    let fmt = |v: &[f64]| {
        v.iter()
            .map(|b| format!("{b}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut notes = Vec::new();
    let verdict = if !consistent_betas.is_empty() {
        notes.push(format!(
            "betas {} match every measured height within its SD (the paper's test)",
            fmt(&consistent_betas)
        ));
        Verdict::Fits
    } else if let Some([a, b]) = matching_range {
        notes.push(format!(
            "no simulated beta matches every height within its SD, but interpolation says betas between {a:.4} and {b:.4} would: the betas simulated are too coarse to decide; simulate some in that range"
        ));
        Verdict::TooCoarse
    } else {
        let hf = interp(beta_best);
        let (worst, m) = hf
            .iter()
            .zip(&meas)
            .map(|(h, m)| ((h - m.h_f_mm).abs() / m.sd_mm, *m))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .expect("measurements are not empty");
        notes.push(format!(
            "NO beta between {lo} and {hi} matches the measurements: at the best beta {beta_best:.4} the simulated h_f still misses the measured {:.2} ± {:.2} mm at h0 = {} mm by {worst:.1} SD",
            m.h_f_mm, m.sd_mm, m.h0_mm
        ));
        Verdict::NoFit
    };
    if sim_betas.len() > 1 && (kbest == 0 || kbest == curve.len() - 1) {
        notes.push(format!(
            "the best estimate lies at the edge of the simulated range ({lo} … {hi}): simulate betas beyond it"
        ));
    }
    if sim_betas.len() > 1 && verdict == Verdict::Fits {
        // Interpolation is only trusted where neighbouring betas differ by less than 2 SD.
        let k = sim_betas
            .windows(2)
            .position(|w| beta_best <= w[1])
            .unwrap_or(0);
        let step = table[k]
            .1
            .iter()
            .zip(&table[k + 1].1)
            .zip(&meas)
            .map(|((a, c), m)| (c - a).abs() / m.sd_mm)
            .fold(0.0, f64::max);
        if step > 2.0 {
            notes.push(format!(
                "h_f changes by {step:.1} SD between the simulated betas {} and {}: the interval is only as good as linear interpolation there",
                sim_betas[k],
                sim_betas[k + 1]
            ));
        }
    }
    if sim_betas.len() < 2 {
        notes.push(
            "only one beta was simulated at every measured height: no interval can be estimated"
                .into(),
        );
    }
    if !skipped.is_empty() {
        notes.push(format!(
            "betas {} were left out: not simulated at every measured height",
            fmt(&skipped)
        ));
    }
    let message = format!(
        "{material}: best beta {beta_best:.5} (interval {beta_low:.5} … {beta_high:.5}, chi² {chi2_min:.2} over {} heights); {}",
        meas.len(),
        notes.join("; ")
    );
    Ok(Calibration {
        material: material.into(),
        h0_mm: meas.iter().map(|m| m.h0_mm).collect(),
        betas: sim_betas,
        chi2,
        consistent_betas,
        beta_best,
        beta_low,
        beta_high,
        chi2_min,
        matching_range,
        verdict,
        message,
        curve,
    })
}

fn distinct(it: impl Iterator<Item = String>) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for s in it {
        if !v.contains(&s) {
            v.push(s);
        }
    }
    v
}
