//! Calibration of the damping ratio beta against measured final sample heights (the paper's
//! method, spec section 7), plus a least-squares best estimate that counts the scatter between
//! packings.
//!
//! For each material the measurements give, per drop height h0, a mean final height m and its
//! standard deviation s. The simulations give, per (beta, h0), the mean of n replicate runs
//! (samples prepared with different `particles.seed`s). The scatter between packings is taken
//! as one SD per drop height, SD_sim(h0), pooled over every beta with at least two replicates
//! (two or three replicates per beta estimate an SD poorly; pooling over the betas of a height
//! assumes the scatter does not depend much on beta, which the measured figures support). The
//! variance of a comparison is then SD_measured² + SD_sim² / n: the measurement's own SD plus
//! the uncertainty of the simulated mean. Without replicates SD_sim is unknown and taken as 0
//! (the paper's, deterministic, view), and the report says so.
//!
//! A simulated beta is *consistent* when its mean h_f lies within m ± sqrt(that variance) at
//! every measured h0 (the paper's test when there are no replicates). The best estimate
//! minimises chi²(beta) = sum over h0 of (h_f(beta, h0) - m)² / (SD_measured² + SD_sim²/n),
//! with the means and the variances interpolated piecewise linearly in log beta between the
//! simulated betas; its interval is where chi² <= chi²_min + Δ, Δ the chi² quantile of one
//! degree of freedom at the stated confidence (1 at the default 68.27%, 3.84 at 95%).

use crate::error::{Error, Result};
use crate::io::results::{Measured, ResultRow};
use serde::Serialize;

/// Points of the beta grid on which the interpolated misfit is evaluated.
const GRID: usize = 2001;

/// Default confidence of the interval: one SD of a normal distribution (Δchi² = 1).
pub const DEFAULT_CONFIDENCE: f64 = 0.682_689_492_137_085_9;

/// Settings of a calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Confidence of the interval (0 < c < 1).
    pub confidence: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            confidence: DEFAULT_CONFIDENCE,
        }
    }
}

/// The error function, to about 1e-15 (a Taylor series below 3, the continued fraction of
/// erfc above).
pub fn erf(x: f64) -> f64 {
    if x < 0.0 {
        return -erf(-x);
    }
    if x < 3.0 {
        // erf x = 2/sqrt(pi) sum_n (-1)^n x^(2n+1) / (n! (2n+1))
        let (mut term, mut sum) = (x, x);
        for n in 1..200 {
            term *= -x * x / n as f64;
            let t = term / (2 * n + 1) as f64;
            sum += t;
            if t.abs() < 1e-17 * sum.abs() {
                break;
            }
        }
        return sum * 2.0 / std::f64::consts::PI.sqrt();
    }
    // erfc x = exp(-x²)/sqrt(pi) · 1/(x + 1/2/(x + 1/(x + 3/2/(x + ...)))), evaluated backwards.
    let mut f = 0.0;
    for k in (1..60).rev() {
        f = (k as f64 / 2.0) / (x + f);
    }
    1.0 - (-x * x).exp() / std::f64::consts::PI.sqrt() / (x + f)
}

/// Δchi² of an interval at `confidence` for one fitted parameter: z² with
/// erf(z / sqrt 2) = confidence.
pub fn delta_chi2(confidence: f64) -> Result<f64> {
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(Error::Other(format!(
            "confidence {confidence} is out of range (allowed: 0 < confidence < 1)"
        )));
    }
    let (mut lo, mut hi) = (0.0_f64, 40.0_f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if erf(mid / std::f64::consts::SQRT_2) < confidence {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok((0.5 * (lo + hi)).powi(2))
}

/// `x` rounded to two significant digits (for suggested betas).
fn round2(x: f64) -> f64 {
    if x <= 0.0 || !x.is_finite() {
        return x;
    }
    let e = x.log10().floor() as i32 - 1;
    let f = 10f64.powi(e);
    // Printed through a string so that 0.0083 is the literal 0.0083.
    format!("{:.*}", (-e).max(0) as usize, (x / f).round() * f)
        .parse()
        .unwrap_or(x)
}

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
    /// The scatter between packings hides the change of h_f between the simulated betas
    /// around the best estimate (less than twice its uncertainty): run more replicates.
    TooNoisy,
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
    /// Replicates of each simulated beta (the fewest over the measured heights).
    pub replicates: Vec<usize>,
    /// Scatter between packings per measured height, mm: the SD of single runs, pooled over
    /// the betas with at least two replicates (None: no replicates, taken as 0).
    pub sim_sd_mm: Vec<Option<f64>>,
    /// Confidence of the interval.
    pub confidence: f64,
    /// chi² rise that bounds the interval at that confidence.
    pub delta_chi2: f64,
    /// Simulated betas whose h_f lies within the measured mean ± SD at every height.
    pub consistent_betas: Vec<f64>,
    /// Least-squares best beta (on the interpolated curve).
    pub beta_best: f64,
    /// Lower end of the interval chi² <= chi²_min + Δchi².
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

/// Calibrates every material of `measured` against `results`, at the default confidence.
pub fn calibrate(results: &[ResultRow], measured: &[Measured]) -> Result<Vec<Calibration>> {
    calibrate_with(results, measured, Options::default())
}

/// Calibrates every material of `measured` against `results` with `opts`.
pub fn calibrate_with(
    results: &[ResultRow],
    measured: &[Measured],
    opts: Options,
) -> Result<Vec<Calibration>> {
    let dchi2 = delta_chi2(opts.confidence)?;
    let mut materials: Vec<&str> = Vec::new();
    for m in measured {
        if !materials.contains(&m.material.as_str()) {
            materials.push(&m.material);
        }
    }
    materials
        .iter()
        .map(|mat| calibrate_material(results, measured, mat, opts.confidence, dchi2))
        .collect()
}

/// The simulated runs of one (beta, h0): their mean h_f, count and sample variance.
#[derive(Clone, Copy, Debug)]
struct Cell {
    mean: f64,
    n: usize,
    /// Sample variance (n - 1 in the denominator); None for a single run.
    var: Option<f64>,
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300)
}

/// Calibrates one material; the interval is chi² <= chi²_min + `dchi2` (`confidence` is
/// reported with it).
pub fn calibrate_material(
    results: &[ResultRow],
    measured: &[Measured],
    material: &str,
    confidence: f64,
    dchi2: f64,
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
    // The runs per (beta, measured height); a beta missing any measured height is left out.
    let lookup = |b: f64, h: f64| -> Option<Cell> {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| same(r.beta, b) && same(r.h0_mm, h))
            .map(|r| r.h_f_mm)
            .collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var =
            (n > 1).then(|| v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64);
        Some(Cell { mean, n, var })
    };
    let mut cells: Vec<(f64, Vec<Cell>)> = Vec::new();
    let mut skipped = Vec::new();
    for &b in &betas {
        let hs: Option<Vec<Cell>> = meas.iter().map(|m| lookup(b, m.h0_mm)).collect();
        match hs {
            Some(v) => cells.push((b, v)),
            None => skipped.push(b),
        }
    }
    if cells.is_empty() {
        return Err(Error::Other(format!(
            "{material}: no simulated beta covers every measured drop height ({} mm); simulated heights: {} mm",
            meas.iter().map(|m| format!("{}", m.h0_mm)).collect::<Vec<_>>().join(", "),
            distinct(rows.iter().map(|r| format!("{}", r.h0_mm))).join(", ")
        )));
    }
    // The scatter between packings per height, pooled over the betas with replicates.
    let sim_sd_mm: Vec<Option<f64>> = (0..meas.len())
        .map(|j| {
            let (mut ss, mut dof) = (0.0, 0usize);
            for (_, c) in &cells {
                if let Some(v) = c[j].var {
                    ss += v * (c[j].n - 1) as f64;
                    dof += c[j].n - 1;
                }
            }
            (dof > 0).then(|| (ss / dof as f64).sqrt())
        })
        .collect();
    // Per beta: the mean h_f and the variance of the comparison, SD_measured² + SD_sim²/n.
    let table: Vec<(f64, Vec<f64>, Vec<f64>)> = cells
        .iter()
        .map(|(b, c)| {
            let means = c.iter().map(|x| x.mean).collect();
            let vars = c
                .iter()
                .zip(&meas)
                .zip(&sim_sd_mm)
                .map(|((x, m), sd)| m.sd_mm.powi(2) + sd.map_or(0.0, |s| s * s) / x.n as f64)
                .collect();
            (*b, means, vars)
        })
        .collect();
    let replicates: Vec<usize> = cells
        .iter()
        .map(|(_, c)| c.iter().map(|x| x.n).min().unwrap_or(0))
        .collect();
    let chi2_of = |hf: &[f64], var: &[f64]| -> f64 {
        hf.iter()
            .zip(&meas)
            .zip(var)
            .map(|((h, m), v)| (h - m.h_f_mm).powi(2) / v)
            .sum()
    };
    let within = |hf: &[f64], var: &[f64]| -> bool {
        hf.iter()
            .zip(&meas)
            .zip(var)
            .all(|((h, m), v)| (h - m.h_f_mm).abs() <= v.sqrt())
    };
    let sim_betas: Vec<f64> = table.iter().map(|t| t.0).collect();
    let chi2: Vec<f64> = table.iter().map(|t| chi2_of(&t.1, &t.2)).collect();
    let consistent_betas: Vec<f64> = table
        .iter()
        .filter(|t| within(&t.1, &t.2))
        .map(|t| t.0)
        .collect();

    // Interpolated misfit on a grid, in log beta where every beta is positive.
    let (lo, hi) = (sim_betas[0], *sim_betas.last().unwrap());
    let log = lo > 0.0;
    let coord = |b: f64| if log { b.ln() } else { b };
    let uncoord = |x: f64| if log { x.exp() } else { x };
    // Means and variances at beta, interpolated between the simulated betas around it.
    let interp = |b: f64| -> (Vec<f64>, Vec<f64>) {
        if sim_betas.len() == 1 {
            return (table[0].1.clone(), table[0].2.clone());
        }
        let x = coord(b);
        let k = sim_betas
            .windows(2)
            .position(|w| b <= w[1])
            .unwrap_or(0)
            .min(sim_betas.len() - 2);
        let (x0, x1) = (coord(sim_betas[k]), coord(sim_betas[k + 1]));
        let f = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
        let mix = |a: &[f64], c: &[f64]| -> Vec<f64> {
            a.iter().zip(c).map(|(a, c)| a + f * (c - a)).collect()
        };
        (
            mix(&table[k].1, &table[k + 1].1),
            mix(&table[k].2, &table[k + 1].2),
        )
    };
    // The grid holds every simulated beta exactly (an interval ending at a simulated beta
    // reports that beta, not its round trip through the logarithm), and evenly spaced points
    // in (log) beta between them.
    let grid: Vec<f64> = if sim_betas.len() == 1 {
        vec![lo]
    } else {
        let span = coord(hi) - coord(lo);
        let mut g = Vec::with_capacity(GRID + sim_betas.len());
        for w in sim_betas.windows(2) {
            let (x0, x1) = (coord(w[0]), coord(w[1]));
            let m = (((x1 - x0) / span * (GRID - 1) as f64).round() as usize).max(1);
            g.push(w[0]);
            for j in 1..m {
                g.push(uncoord(x0 + (x1 - x0) * j as f64 / m as f64));
            }
        }
        g.push(hi);
        g
    };
    let curve: Vec<(f64, f64)> = grid
        .iter()
        .map(|&b| {
            let (h, v) = interp(b);
            (b, chi2_of(&h, &v))
        })
        .collect();
    let (kbest, &(beta_best, chi2_min)) = curve
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .expect("grid is not empty");
    let mut kl = kbest;
    while kl > 0 && curve[kl - 1].1 <= chi2_min + dchi2 {
        kl -= 1;
    }
    let mut kh = kbest;
    while kh + 1 < curve.len() && curve[kh + 1].1 <= chi2_min + dchi2 {
        kh += 1;
    }
    let (beta_low, beta_high) = (curve[kl].0, curve[kh].0);
    let matching: Vec<f64> = grid
        .iter()
        .copied()
        .filter(|&b| {
            let (h, v) = interp(b);
            within(&h, &v)
        })
        .collect();
    let matching_range = (!matching.is_empty()).then(|| [matching[0], *matching.last().unwrap()]);

    let fmt = |v: &[f64]| {
        v.iter()
            .map(|b| format!("{b}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let n_b = sim_betas.len();
    // Betas to simulate beyond either end of the range: two more log steps of the grid's own
    // spacing there (a factor 2 with a single beta).
    let above = || {
        let r = if n_b > 1 && sim_betas[n_b - 2] > 0.0 {
            hi / sim_betas[n_b - 2]
        } else {
            2.0
        };
        format!("{} and {}", round2(hi * r), round2(hi * r * r))
    };
    let below = || {
        let r = if n_b > 1 { sim_betas[1] / lo } else { 2.0 };
        format!("{} and {}", round2(lo / r), round2(lo / r / r))
    };
    let replicated = sim_sd_mm.iter().any(Option::is_some);
    let mut notes = Vec::new();
    let mut verdict = if !consistent_betas.is_empty() {
        notes.push(format!(
            "betas {} match every measured height within its SD (the paper's test{})",
            fmt(&consistent_betas),
            if replicated {
                ", with the SD of the replicate means added"
            } else {
                ""
            }
        ));
        if consistent_betas.contains(&hi) {
            notes.push(format!(
                "{hi} is the largest simulated beta, so larger betas may match as well: add betas {}",
                above()
            ));
        }
        if consistent_betas.contains(&lo) && n_b > 1 && lo > 0.0 {
            notes.push(format!(
                "{lo} is the smallest simulated beta, so smaller betas may match as well: add betas {}",
                below()
            ));
        }
        Verdict::Fits
    } else if let Some([a, b]) = matching_range {
        notes.push(format!(
            "no simulated beta matches every height within its SD, but interpolation says betas between {a:.4} and {b:.4} would: the betas simulated are too coarse to decide; simulate some in that range"
        ));
        Verdict::TooCoarse
    } else {
        let (hf, var) = interp(beta_best);
        let (worst, m) = hf
            .iter()
            .zip(&meas)
            .zip(&var)
            .map(|((h, m), v)| ((h - m.h_f_mm).abs() / v.sqrt(), *m))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .expect("measurements are not empty");
        notes.push(format!(
            "NO beta between {lo} and {hi} matches the measurements: at the best beta {beta_best:.4} the simulated h_f still misses the measured {:.2} ± {:.2} mm at h0 = {} mm by {worst:.1} SD",
            m.h_f_mm, m.sd_mm, m.h0_mm
        ));
        Verdict::NoFit
    };
    if n_b > 1 && (kbest == 0 || kbest == curve.len() - 1) {
        let beyond = if kbest == 0 && lo > 0.0 {
            format!(" (e.g. {})", below())
        } else if kbest == 0 {
            String::new()
        } else {
            format!(" (e.g. {})", above())
        };
        notes.push(format!(
            "the best estimate lies at the edge of the simulated range ({lo} … {hi}): simulate betas beyond it{beyond}"
        ));
    }
    // The window of simulated betas around the best estimate.
    let k = sim_betas
        .windows(2)
        .position(|w| beta_best <= w[1])
        .unwrap_or(0)
        .min(n_b.saturating_sub(2));
    if n_b > 1 && verdict == Verdict::Fits {
        // Interpolation is only trusted where neighbouring betas differ by less than 2 SD.
        let step = table[k]
            .1
            .iter()
            .zip(&table[k + 1].1)
            .zip(&table[k].2)
            .map(|((a, c), v)| (c - a).abs() / v.sqrt())
            .fold(0.0, f64::max);
        if step > 2.0 {
            notes.push(format!(
                "h_f changes by {step:.1} SD between the simulated betas {} and {}: the interval is only as good as linear interpolation there",
                sim_betas[k],
                sim_betas[k + 1]
            ));
        }
    }
    // Too noisy: at no measured height does the mean h_f change between the two betas around
    // the best estimate by more than twice the uncertainty of that change from the scatter
    // between packings (SD_sim sqrt(1/n_A + 1/n_B)): the two cannot be told apart at about
    // 95%, and which is picked is chance.
    if n_b > 1 && replicated && verdict != Verdict::NoFit {
        let best_height = (0..meas.len())
            .filter_map(|j| {
                let sd = sim_sd_mm[j]?;
                let (na, nb) = (cells[k].1[j].n, cells[k + 1].1[j].n);
                let change = (table[k + 1].1[j] - table[k].1[j]).abs();
                let u = sd * (1.0 / na as f64 + 1.0 / nb as f64).sqrt();
                Some((change / u, j, change, u, sd, na.min(nb)))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((ratio, j, change, u, sd, n)) = best_height {
            if ratio < 2.0 {
                notes.push(format!(
                    "too noisy: the scatter between packings ({sd:.2} mm between single runs, {u:.2} mm on the difference of two means of {n} runs) exceeds the change of h_f between betas {} and {}: at most {change:.2} mm (at h0 = {} mm), less than twice that uncertainty: run more replicates",
                    sim_betas[k],
                    sim_betas[k + 1],
                    meas[j].h0_mm
                ));
                verdict = Verdict::TooNoisy;
            }
        }
    }
    if !replicated {
        notes.push(
            "one run per beta and height: the scatter between packings is unknown and counted as zero (give the sweep seeds = [1, 2, 3] for replicates)"
                .into(),
        );
    }
    if n_b < 2 {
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
        "{material}: best beta {beta_best:.5} ({:.1}% interval {beta_low:.5} … {beta_high:.5}, chi² {chi2_min:.2} over {} heights); {}",
        100.0 * confidence,
        meas.len(),
        notes.join("; ")
    );
    Ok(Calibration {
        material: material.into(),
        h0_mm: meas.iter().map(|m| m.h0_mm).collect(),
        betas: sim_betas,
        chi2,
        replicates,
        sim_sd_mm,
        confidence,
        delta_chi2: dchi2,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_and_the_chi2_quantiles_match_tables() {
        // Abramowitz & Stegun, table 7.1.
        for (x, want) in [
            (0.5, 0.520_499_877_813_047),
            (1.0, 0.842_700_792_949_715),
            (2.0, 0.995_322_265_018_953),
            (3.5, 0.999_999_256_901_628),
        ] {
            assert!((erf(x) - want).abs() < 1e-13, "erf({x}) = {}", erf(x));
        }
        // One degree of freedom: 1 at 68.27%, 2.706 at 90%, 3.841 at 95% (chi² tables).
        assert!((delta_chi2(DEFAULT_CONFIDENCE).unwrap() - 1.0).abs() < 1e-9);
        assert!((delta_chi2(0.90).unwrap() - 2.705_543).abs() < 1e-5);
        assert!((delta_chi2(0.95).unwrap() - 3.841_459).abs() < 1e-5);
        assert!(delta_chi2(1.0).unwrap_err().to_string().contains("allowed"));
    }

    #[test]
    fn suggested_betas_are_round() {
        assert_eq!(round2(0.005 * 5.0 / 3.0), 0.0083);
        assert_eq!(round2(0.0005 / 2.0), 0.00025);
        assert_eq!(round2(0.1389), 0.14);
    }
}
