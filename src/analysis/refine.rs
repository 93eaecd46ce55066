//! Adaptive refinement of a calibration: betas and replicates added where they decide the
//! answer, until the interval on beta is narrower than a tolerance or a budget of drops is
//! spent.
//!
//! Each round calibrates every measured material on all runs so far ([`super::calibrate`]) and
//! then, per material not yet refined:
//! - `too_noisy`, or no replicates yet (the scatter between packings is unknown, so the first
//!   step measures it): one more replicate (seed) of every sample, at every beta;
//! - the best estimate at the edge of the simulated range: one beta beyond it, a log step of
//!   the grid's spacing there;
//! - otherwise a log-spaced bisection (the geometric mean, to three significant digits) of
//!   each window of neighbouring simulated betas wider than the tolerance that holds the best
//!   estimate or an end of the interval: where the misfit is lowest, or where the measured
//!   mean falls between simulated h_f.
//!
//! A material is refined when its interval and the window of simulated betas around its best
//! estimate are both narrower than the tolerance factor (so that the answer rests on
//! simulations near it, not on a long interpolation), and its verdict is not `too_noisy`.

use super::calibrate::{calibrate_with, Calibration, Options, Verdict};
use crate::error::{Error, Result};
use crate::io::results::{Measured, ResultRow};
use serde::{Deserialize, Serialize};

/// Settings of a refinement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineOptions {
    /// Target width of the interval, as a factor on beta (> 1): beta_high / beta_low.
    pub tolerance: f64,
    /// Most drops (cases) in all, the first round's included.
    pub budget: usize,
    /// Confidence of the interval.
    pub confidence: f64,
}

/// What is simulated: the betas and the number of replicates per sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Betas, in the order they were added (the sweep's order: names stay).
    pub betas: Vec<f64>,
    /// Replicates (seeds) per sample.
    pub replicates: usize,
}

/// One material's state after a round.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoundMaterial {
    /// Material name.
    pub material: String,
    /// Best estimate.
    pub beta_best: f64,
    /// Interval.
    pub beta_low: f64,
    /// Interval.
    pub beta_high: f64,
    /// Verdict of the calibration (snake_case, as in calibration.json).
    pub verdict: String,
}

/// One round: what was simulated, what the calibration said, what was added next.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Round {
    /// The plan simulated in this round.
    pub plan: Plan,
    /// Drops (cases) finished after it.
    pub drops: usize,
    /// Per material, the calibration after it.
    pub materials: Vec<RoundMaterial>,
    /// Betas added for the next round.
    pub added_betas: Vec<f64>,
    /// Replicates added for the next round.
    pub added_replicates: usize,
    /// Why the refinement stopped after this round (None: it went on).
    pub stopped: Option<String>,
}

/// `x` to three significant digits (through a string: 0.0013 is the literal 0.0013).
fn round3(x: f64) -> f64 {
    if x <= 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.2e}").parse().unwrap_or(x)
}

fn has(list: &[f64], b: f64) -> bool {
    list.iter()
        .any(|&x| (x - b).abs() <= 1e-9 * x.abs().max(b.abs()))
}

/// Whether `c` is refined to `tol`, and if not, the betas to add (and whether to add a
/// replicate).
fn needs(c: &Calibration, tol: f64) -> (bool, Vec<f64>, bool) {
    let sim = &c.betas;
    let n = sim.len();
    // Without replicates the scatter between packings is unknown: measure it first.
    if c.verdict == Verdict::TooNoisy || c.sim_sd_mm.iter().all(Option::is_none) {
        return (false, Vec::new(), true);
    }
    if n == 0 {
        return (true, Vec::new(), false);
    }
    let (lo, hi) = (sim[0], sim[n - 1]);
    let step = |a: f64, b: f64| if a > 0.0 { b / a } else { 2.0 };
    if n == 1 {
        return (false, vec![round3(lo * 2.0), round3(lo / 2.0)], false);
    }
    if c.beta_best <= lo && lo > 0.0 {
        return (false, vec![round3(lo / step(lo, sim[1]))], false);
    }
    if c.beta_best >= hi {
        return (false, vec![round3(hi * step(sim[n - 2], hi))], false);
    }
    let window = |b: f64| {
        let k = sim
            .windows(2)
            .position(|w| b <= w[1])
            .unwrap_or(0)
            .min(n - 2);
        (sim[k], sim[k + 1])
    };
    let (a, b) = window(c.beta_best);
    let narrow = c.beta_high / c.beta_low <= tol && b / a <= tol;
    if narrow {
        return (true, Vec::new(), false);
    }
    let mut add = Vec::new();
    for x in [c.beta_best, c.beta_low, c.beta_high] {
        let (a, b) = window(x);
        if a > 0.0 && b / a > tol {
            let mid = round3((a * b).sqrt());
            if !has(sim, mid) && !has(&add, mid) && mid > a && mid < b {
                add.push(mid);
            }
        }
    }
    (add.is_empty(), add, false)
}

/// Refines from `plan`: `simulate(plan)` returns every run of the plan (finished ones kept,
/// so a resumed refinement repeats nothing); `report` hears each round as it ends. Returns the
/// rounds.
pub fn refine(
    mut plan: Plan,
    measured: &[Measured],
    opts: RefineOptions,
    simulate: &mut dyn FnMut(&Plan) -> Result<Vec<ResultRow>>,
    report: &mut dyn FnMut(&Round),
) -> Result<Vec<Round>> {
    if !(opts.tolerance.is_finite() && opts.tolerance > 1.0) {
        return Err(Error::Other(format!(
            "tolerance {} is out of range (allowed: a factor > 1, e.g. 1.2)",
            opts.tolerance
        )));
    }
    let mut rounds = Vec::new();
    loop {
        let runs = simulate(&plan)?;
        let cals = calibrate_with(
            &runs,
            measured,
            Options {
                confidence: opts.confidence,
            },
        )?;
        let mut add_betas: Vec<f64> = Vec::new();
        let mut add_rep = false;
        let mut all_narrow = true;
        for c in &cals {
            let (narrow, betas, rep) = needs(c, opts.tolerance);
            all_narrow &= narrow && c.beta_high / c.beta_low <= opts.tolerance;
            for b in betas {
                if !has(&plan.betas, b) && !has(&add_betas, b) && b > 0.0 && b <= 1.0 {
                    add_betas.push(b);
                }
            }
            add_rep |= rep;
        }
        // Drops per (beta, replicate): every height of every sample.
        let per = runs.len() / (plan.betas.len() * plan.replicates).max(1);
        let cost = add_betas.len() * plan.replicates * per
            + if add_rep {
                (plan.betas.len() + add_betas.len()) * per
            } else {
                0
            };
        let stopped = if add_betas.is_empty() && !add_rep && all_narrow {
            Some(format!(
                "refined: every interval and the simulated betas around each best estimate are within a factor {}",
                opts.tolerance
            ))
        } else if add_betas.is_empty() && !add_rep {
            Some(format!(
                "no simulated beta would narrow the interval further: the simulated betas around it are within a factor {}, and its width is set by the measured SD (and the scatter between packings)",
                opts.tolerance
            ))
        } else if runs.len() + cost > opts.budget {
            Some(format!(
                "budget spent: {} drops done, the next round needs {cost} more (budget {})",
                runs.len(),
                opts.budget
            ))
        } else {
            None
        };
        let round = Round {
            plan: plan.clone(),
            drops: runs.len(),
            materials: cals
                .iter()
                .map(|c| RoundMaterial {
                    material: c.material.clone(),
                    beta_best: c.beta_best,
                    beta_low: c.beta_low,
                    beta_high: c.beta_high,
                    verdict: serde_json::to_value(c.verdict)
                        .ok()
                        .and_then(|v| v.as_str().map(str::to_string))
                        .unwrap_or_default(),
                })
                .collect(),
            added_betas: if stopped.is_none() {
                add_betas.clone()
            } else {
                Vec::new()
            },
            added_replicates: (stopped.is_none() && add_rep) as usize,
            stopped: stopped.clone(),
        };
        report(&round);
        rounds.push(round);
        if stopped.is_some() {
            return Ok(rounds);
        }
        plan.betas.extend(add_betas);
        plan.replicates += add_rep as usize;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_significant_digits() {
        assert_eq!(round3((0.001f64 * 0.002).sqrt()), 0.00141);
        assert_eq!(round3(0.0012970), 0.0013);
    }
}
