//! Calibration of several contact parameters at once (beta, friction, rolling friction) with a
//! posterior, by sequential design: a Halton design over the prior box first, then rounds drawn
//! from the posterior (see docs/validation.md, "Calibration of several parameters").
//!
//! - **Prior**: a box per parameter, uniform, or log-uniform where it spans decades (beta).
//!   Inside, every parameter is mapped to the unit interval (`u`, linear in the value or in
//!   its logarithm); the design, the surrogate and the posterior grid live in those
//!   coordinates.
//! - **Data**: targets, each one observable (h_f, the surface-rule height, the packing
//!   fraction) of one material at one drop height, with its measurement SD.
//! - **Surrogate**: per target a response surface in `u`, least squares weighted by the
//!   replicates of each point: the full quadratic or the plane, whichever misses the
//!   held-back points less (leave-one-out; the plane alone while there are too few points
//!   for the quadratic and its check). DEM responses to beta (in log) and friction are smooth and monotone over the
//!   boxes a user gives, and a quadratic has few coefficients, so a few dozen drops fix it
//!   (a Gaussian process would interpolate the packing scatter instead of smoothing it). Its
//!   error is checked against held-back simulations: the leave-one-out residuals (exact for a
//!   linear smoother, r_i / (1 - h_ii)); the part of their mean square that the scatter
//!   between packings does not explain is added to the variance as model error.
//! - **Likelihood**: a multivariate Student-t over the targets ([`Likelihood`]). Per target
//!   the variance is SD_measured² + SD_sim²/n + s_model²: the measurement's SD (which, for
//!   one measured sample, holds its own packing's scatter: so a new packing differs from the
//!   surrogate by sqrt(SD_sim² (1 + 1/n) + noise²)), the design's mean over its n packings
//!   (pooled scatter between packings, as the one-beta calibration estimates it; every design
//!   point drops the same n prepared packings, so their mean deviation is shared and does not
//!   average out over points) and the surrogate's model error. Between targets of one
//!   material the packing parts are correlated as the design's replicates are (one packing
//!   dropped from several heights deviates alike; h_f and the packing fraction of one drop
//!   are anticorrelated). The t carries the uncertainty of the scatter estimate: its degrees
//!   of freedom are Satterthwaite's, from the scatter split into a part per packing shared by
//!   every point (K − 1 degrees of freedom for K packings) and each drop's own.
//! - **Posterior**: on a grid over the unit box (cell centres, 2001 cells for one parameter,
//!   121² for two, 41³ for three), normalised; marginal quantiles for ci68 / ci95, means, SDs,
//!   correlations in `u` (log beta for a log prior), and the highest-density region for the
//!   joint credible region.
//! - **Next round**: new design points drawn from the grid posterior (a cell by its mass,
//!   then a uniform point inside it: importance resampling), one in four from the Halton
//!   sequence over the whole box instead, so the surrogate stays checked away from the mode.
//! - **Convergence**: every parameter's posterior mean moved by less than 0.2 posterior SD
//!   and its SD by less than 20% since the previous round.

use crate::error::{Error, Result};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The parameters a calibration can fit, in the order posterior.json lists them.
pub const PARAMETERS: [&str; 3] = ["beta", "friction", "rolling_friction"];

/// Shape of a prior box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// Uniform in the value.
    Linear,
    /// Uniform in the logarithm of the value (log-uniform).
    Log,
}

/// The prior of one parameter: a box `lo ..= hi` in its own unit (beta and the frictions are
/// dimensionless).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prior {
    /// Parameter name (one of [`PARAMETERS`]).
    pub name: String,
    /// Lower end of the box.
    pub lo: f64,
    /// Upper end of the box.
    pub hi: f64,
    /// Uniform or log-uniform.
    pub scale: Scale,
}

impl Prior {
    /// Parses `name=lo:hi` or `name=log:lo:hi` (as `--prior` takes it).
    pub fn parse(spec: &str) -> Result<Prior> {
        let bad = |m: String| Error::Other(format!("--prior {spec}: {m}"));
        let (name, rest) = spec.split_once('=').ok_or_else(|| {
            bad("expected NAME=LO:HI or NAME=log:LO:HI (e.g. beta=log:0.0005:0.01)".into())
        })?;
        let name = name.trim();
        if !PARAMETERS.contains(&name) {
            return Err(bad(format!(
                "unknown parameter '{name}' (allowed: {})",
                PARAMETERS.join(", ")
            )));
        }
        let parts: Vec<&str> = rest.split(':').map(str::trim).collect();
        let (scale, nums) = match parts.as_slice() {
            ["log", a, b] => (Scale::Log, [*a, *b]),
            ["lin" | "linear", a, b] | [a, b] => (Scale::Linear, [*a, *b]),
            _ => {
                return Err(bad(
                    "expected LO:HI or log:LO:HI (allowed scales: log, linear)".into(),
                ))
            }
        };
        let num = |s: &str| {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("'{s}' is not a number")))
        };
        let (lo, hi) = (num(nums[0])?, num(nums[1])?);
        let p = Prior {
            name: name.into(),
            lo,
            hi,
            scale,
        };
        p.check().map_err(|e| bad(e.to_string()))?;
        Ok(p)
    }

    /// Checks the box against the parameter's range.
    pub fn check(&self) -> Result<()> {
        let (lo, hi) = (self.lo, self.hi);
        let top = if self.name == "beta" { 1.0 } else { 10.0 };
        if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi <= top && lo < hi) {
            return Err(Error::Other(format!(
                "{}: box {lo} … {hi} is out of range (allowed: 0 <= lo < hi <= {top})",
                self.name
            )));
        }
        if self.scale == Scale::Log && lo <= 0.0 {
            return Err(Error::Other(format!(
                "{}: a log prior needs lo > 0 (got {lo}; allowed: 0 < lo < hi)",
                self.name
            )));
        }
        Ok(())
    }

    /// The unit coordinate of value `x` (0 at `lo`, 1 at `hi`).
    pub fn to_unit(&self, x: f64) -> f64 {
        match self.scale {
            Scale::Linear => (x - self.lo) / (self.hi - self.lo),
            Scale::Log => (x / self.lo).ln() / (self.hi / self.lo).ln(),
        }
    }

    /// The value at unit coordinate `u`.
    pub fn from_unit(&self, u: f64) -> f64 {
        match self.scale {
            Scale::Linear => self.lo + u * (self.hi - self.lo),
            Scale::Log => self.lo * (self.hi / self.lo).powf(u),
        }
    }
}

/// The radical inverse of `index` in `base`: the Halton sequence's coordinate.
pub fn halton(mut index: usize, base: usize) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while index > 0 {
        f /= base as f64;
        r += f * (index % base) as f64;
        index /= base;
    }
    r
}

/// Point `k` of the `d`-dimensional Halton design in the unit box (bases 2, 3, 5; the
/// sequence starts at index 1, skipping the corner at the origin).
pub fn halton_point(k: usize, d: usize) -> Vec<f64> {
    const BASES: [usize; 3] = [2, 3, 5];
    (0..d).map(|j| halton(k + 1, BASES[j])).collect()
}

/// Which simulated quantity a target compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Observable {
    /// Final height by the column rule, mm.
    #[serde(rename = "h_f_mm")]
    HF,
    /// Final height by the (highest + lowest)/2 rule, mm.
    #[serde(rename = "h_f_surface_mm")]
    HFSurface,
    /// Solid fraction over A h_f.
    PackingFraction,
}

impl Observable {
    /// Its name in files and plots.
    pub fn name(self) -> &'static str {
        match self {
            Observable::HF => "h_f_mm",
            Observable::HFSurface => "h_f_surface_mm",
            Observable::PackingFraction => "packing_fraction",
        }
    }
}

/// One measured quantity: an observable of a material at a drop height with its SD.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// What is measured.
    pub observable: Observable,
    /// Material name.
    pub material: String,
    /// Drop height, mm.
    pub h0_mm: f64,
    /// Measured mean, in the observable's unit.
    pub value: f64,
    /// Its measurement SD, same unit (> 0).
    pub sd: f64,
}

/// One finished drop at a design point.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// Parameter values, in the order of the priors.
    pub params: Vec<f64>,
    /// Material name.
    pub material: String,
    /// Drop height, mm.
    pub h0_mm: f64,
    /// Final height (column rule), mm.
    pub h_f_mm: f64,
    /// Final height (surface rule), mm.
    pub h_f_surface_mm: f64,
    /// Packing fraction.
    pub packing_fraction: f64,
    /// Which prepared packing was dropped: the sweep's replicate number (1 for its first
    /// seed). The runs of one packing of one material share its deviation across heights and
    /// observables; the likelihood estimates that correlation from them.
    pub packing: usize,
}

impl Run {
    /// The run of a sweep's result row dropped at the parameter values `params` (in the order
    /// of the priors).
    pub fn from_row(params: Vec<f64>, r: &crate::io::results::ResultRow) -> Run {
        Run {
            params,
            material: r.material.clone(),
            h0_mm: r.h0_mm,
            h_f_mm: r.h_f_mm,
            h_f_surface_mm: r.h_f_surface_mm,
            packing_fraction: r.packing_fraction,
            packing: r.replicate,
        }
    }

    fn value(&self, o: Observable) -> f64 {
        match o {
            Observable::HF => self.h_f_mm,
            Observable::HFSurface => self.h_f_surface_mm,
            Observable::PackingFraction => self.packing_fraction,
        }
    }
}

/// One parameter's posterior, as posterior.json gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Marginal {
    /// Posterior mean, in the parameter's unit.
    pub mean: f64,
    /// Posterior SD.
    pub sd: f64,
    /// Central 68.27% credible interval (equal tails).
    pub ci68: [f64; 2],
    /// Central 95% credible interval.
    pub ci95: [f64; 2],
}

/// `DIR/posterior.json`: the posterior summary, the simulated samples with their likelihood
/// weights, the drops it took and whether the rounds converged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PosteriorFile {
    /// Per parameter (named as in [`PARAMETERS`]), its marginal.
    pub parameters: BTreeMap<String, Marginal>,
    /// Correlation matrix of the parameters, in the order of `parameters` (alphabetical: the
    /// order of [`PARAMETERS`]), in the prior's coordinates (log beta for a log prior).
    pub correlation: Vec<Vec<f64>>,
    /// The simulated design points: parameter values and `weight`, the normalised likelihood
    /// of the point's own simulated means.
    pub samples: Vec<BTreeMap<String, f64>>,
    /// Drops simulated.
    pub drops: usize,
    /// Whether the posterior stopped moving before the budget was spent.
    pub converged: bool,
}

/// The surrogate of one target and how well it predicts held-back points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurrogateCheck {
    /// Observable.
    pub observable: Observable,
    /// Material.
    pub material: String,
    /// Drop height, mm.
    pub h0_mm: f64,
    /// Terms of the regression (1 + d linear, 1 + d + d(d+1)/2 quadratic).
    pub terms: usize,
    /// RMS leave-one-out error against the held-back design points' means.
    pub loo_rms: f64,
    /// Model error added to the variance: the part of the leave-one-out mean square the
    /// scatter between packings does not explain.
    pub model_sd: f64,
    /// Scatter between packings (SD of single runs; None: no replicates).
    pub sim_sd: Option<f64>,
}

/// A posterior computed from the runs so far.
#[derive(Clone, Debug)]
pub struct Posterior {
    /// The priors, in [`PARAMETERS`] order.
    pub priors: Vec<Prior>,
    /// Cells per dimension of the grid.
    pub cells: usize,
    /// Normalised posterior mass per grid cell (row-major, the first parameter slowest).
    pub mass: Vec<f64>,
    /// Summary per parameter.
    pub marginals: Vec<Marginal>,
    /// Mean and SD in unit coordinates, per parameter (for convergence).
    pub unit_mean_sd: Vec<(f64, f64)>,
    /// Correlation matrix in unit coordinates.
    pub correlation: Vec<Vec<f64>>,
    /// The design points (values) with their likelihood weights.
    pub samples: Vec<(Vec<f64>, f64)>,
    /// Surrogate checks, per target.
    pub surrogates: Vec<SurrogateCheck>,
    /// Per target, the fitted mean and its 1-SD band (the likelihood's SD less the
    /// measurement's) at the posterior mean, and per design point the simulated mean.
    pub fits: Vec<Fit>,
    /// Warnings in words: ridges, unconstrained parameters, a poor surrogate.
    pub notes: Vec<String>,
    /// Drops used.
    pub drops: usize,
}

/// An observable's fit against one parameter: for the report's fit plots.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Fit {
    /// The target.
    pub target: Target,
    /// The surrogate at the posterior mean.
    pub at_mean: f64,
    /// The model's SD there (scatter of the simulated mean and model error).
    pub band_sd: f64,
    /// Per design point: parameter values and the simulated mean.
    pub points: Vec<(Vec<f64>, f64)>,
    /// The surrogate along each parameter (the others at their posterior means): (value,
    /// prediction) pairs.
    pub curves: Vec<Vec<(f64, f64)>>,
}

/// Number of regression terms in `d` dimensions.
fn terms(d: usize, quadratic: bool) -> usize {
    if quadratic {
        1 + d + d * (d + 1) / 2
    } else {
        1 + d
    }
}

/// The regression features at unit point `u` (centred at 0.5).
fn features(u: &[f64], quadratic: bool, out: &mut Vec<f64>) {
    out.clear();
    out.push(1.0);
    for &x in u {
        out.push(x - 0.5);
    }
    if quadratic {
        for i in 0..u.len() {
            for j in i..u.len() {
                out.push((u[i] - 0.5) * (u[j] - 0.5));
            }
        }
    }
}

/// Solves the symmetric positive definite `a x = b` (n × n, row-major) by Cholesky; None when
/// it is singular.
fn cholesky_solve(a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                if s <= 1e-12 * a[i * n + i].abs().max(1e-300) {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    let mut y = b.to_vec();
    for i in 0..n {
        for k in 0..i {
            y[i] -= l[i * n + k] * y[k];
        }
        y[i] /= l[i * n + i];
    }
    for i in (0..n).rev() {
        for k in i + 1..n {
            y[i] -= l[k * n + i] * y[k];
        }
        y[i] /= l[i * n + i];
    }
    Some(y)
}

/// A weighted least-squares response surface.
struct Surface {
    quadratic: bool,
    coef: Vec<f64>,
}

impl Surface {
    /// Fits `y` at unit points `u` with weights `w`; also returns the leave-one-out residuals.
    fn fit(u: &[Vec<f64>], y: &[f64], w: &[f64], quadratic: bool) -> Option<(Surface, Vec<f64>)> {
        let d = u[0].len();
        let p = terms(d, quadratic);
        let mut ata = vec![0.0; p * p];
        let mut aty = vec![0.0; p];
        let mut f = Vec::with_capacity(p);
        for ((x, &yi), &wi) in u.iter().zip(y).zip(w) {
            features(x, quadratic, &mut f);
            for i in 0..p {
                aty[i] += wi * f[i] * yi;
                for j in 0..p {
                    ata[i * p + j] += wi * f[i] * f[j];
                }
            }
        }
        let coef = cholesky_solve(&ata, &aty, p)?;
        let s = Surface { quadratic, coef };
        // Leave-one-out residual r_i / (1 - h_ii), h_ii = w_i f_i' (A'WA)^-1 f_i.
        let mut loo = Vec::with_capacity(u.len());
        for ((x, &yi), &wi) in u.iter().zip(y).zip(w) {
            features(x, quadratic, &mut f);
            let z = cholesky_solve(&ata, &f, p)?;
            let h: f64 = wi * f.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>();
            let r = yi - s.at(x);
            loo.push(if h < 1.0 - 1e-9 {
                r / (1.0 - h)
            } else {
                f64::NAN
            });
        }
        Some((s, loo))
    }

    fn at(&self, u: &[f64]) -> f64 {
        let mut f = Vec::with_capacity(self.coef.len());
        features(u, self.quadratic, &mut f);
        f.iter().zip(&self.coef).map(|(a, b)| a * b).sum()
    }
}

/// One design point's runs per target.
struct Point {
    params: Vec<f64>,
    unit: Vec<f64>,
    /// Per target: mean, count, sample variance.
    cells: Vec<Option<(f64, usize, Option<f64>)>>,
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300)
}

/// Cells per dimension of the posterior grid.
pub fn grid_cells(d: usize) -> usize {
    match d {
        1 => 2001,
        2 => 121,
        _ => 41,
    }
}

/// The posterior of `priors` given `targets` and the `runs` so far.
///
/// # Errors
/// No target, no run inside the prior box, too few design points inside it for a surface,
/// or a target no design point simulated.
pub fn posterior(priors: &[Prior], targets: &[Target], runs: &[Run]) -> Result<Posterior> {
    let d = priors.len();
    if d == 0 || d > 3 {
        return Err(Error::Other(format!(
            "{d} parameters (allowed: 1 to 3 of {})",
            PARAMETERS.join(", ")
        )));
    }
    if targets.is_empty() {
        return Err(Error::Other("no measurements to calibrate against".into()));
    }
    // Design points inside the box (a point on its edge counts).
    let inside = |p: &[f64]| {
        priors.iter().zip(p).all(|(pr, &x)| {
            let u = pr.to_unit(x);
            (-1e-9..=1.0 + 1e-9).contains(&u)
        })
    };
    let mut points: Vec<Point> = Vec::new();
    let mut outside = 0usize;
    for r in runs {
        if !inside(&r.params) {
            outside += 1;
            continue;
        }
        if !points
            .iter()
            .any(|p| p.params.iter().zip(&r.params).all(|(a, b)| same(*a, *b)))
        {
            points.push(Point {
                params: r.params.clone(),
                unit: priors
                    .iter()
                    .zip(&r.params)
                    .map(|(pr, &x)| pr.to_unit(x).clamp(0.0, 1.0))
                    .collect(),
                cells: Vec::new(),
            });
        }
    }
    if points.is_empty() {
        let box_text: Vec<String> = priors
            .iter()
            .map(|p| format!("{} {} … {}", p.name, p.lo, p.hi))
            .collect();
        return Err(Error::Other(format!(
            "the prior box ({}) excludes every simulated point ({outside} drops outside it): widen the box or simulate inside it",
            box_text.join(", ")
        )));
    }
    for p in &mut points {
        p.cells = targets
            .iter()
            .map(|t| {
                let v: Vec<f64> = runs
                    .iter()
                    .filter(|r| {
                        r.material == t.material
                            && same(r.h0_mm, t.h0_mm)
                            && r.params.iter().zip(&p.params).all(|(a, b)| same(*a, *b))
                    })
                    .map(|r| r.value(t.observable))
                    .filter(|x| x.is_finite())
                    .collect();
                if v.is_empty() {
                    return None;
                }
                let n = v.len();
                let m = v.iter().sum::<f64>() / n as f64;
                let var = (n > 1)
                    .then(|| v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64);
                Some((m, n, var))
            })
            .collect();
    }
    let drops = runs.iter().filter(|r| inside(&r.params)).count();
    // Per target: pooled scatter, surface, model error, replicates.
    let mut surfaces = Vec::new();
    let mut checks = Vec::new();
    let mut base_var = Vec::new();
    // Per target: the scatter's degrees of freedom and the design points' fewest replicates.
    let mut scatter_dof = Vec::new();
    let mut replicates = Vec::new();
    for (j, t) in targets.iter().enumerate() {
        let have: Vec<&Point> = points.iter().filter(|p| p.cells[j].is_some()).collect();
        let (mut ss, mut dof) = (0.0, 0usize);
        for p in &have {
            let (_, n, var) = p.cells[j].unwrap();
            if let Some(v) = var {
                ss += v * (n - 1) as f64;
                dof += n - 1;
            }
        }
        let sim_sd = (dof > 0).then(|| (ss / dof as f64).sqrt());
        let split = packing_split(j, t, &have, runs);
        // The scatter estimate's degrees of freedom: n - 1 per design point summed, unless
        // a part of it is a deviation per packing shared by every point, which only the K
        // packings tell (K - 1 degrees of freedom): then Satterthwaite's for the sum.
        let eff_dof = match split {
            Some(sp) => sp.dof(),
            _ => dof as f64,
        };
        if have.len() < terms(d, false) + 1 {
            return Err(Error::Other(format!(
                "{} of {} at h0 = {} mm: {} design point(s) inside the prior box simulated it; the surrogate needs at least {}",
                t.observable.name(),
                t.material,
                t.h0_mm,
                have.len(),
                terms(d, false) + 1
            )));
        }
        let u: Vec<Vec<f64>> = have.iter().map(|p| p.unit.clone()).collect();
        let y: Vec<f64> = have.iter().map(|p| p.cells[j].unwrap().0).collect();
        let w: Vec<f64> = have.iter().map(|p| p.cells[j].unwrap().1 as f64).collect();
        // The full quadratic where the points allow it, and the plane: whichever predicts the
        // held-back points better (the smaller mean square leave-one-out residual; one it
        // cannot check counts as a miss). The quadratic follows curvature, but with a dozen
        // points and six terms it can bend through the scatter between packings: on the
        // demo's drops it missed held-back points at 225 mm by 1.15 mm RMS, the plane by 0.62.
        let candidates: &[bool] = if have.len() >= terms(d, true) + 2 {
            &[true, false]
        } else {
            &[false]
        };
        let score = |loo: &[f64]| {
            loo.iter()
                .map(|e| if e.is_finite() { e * e } else { f64::INFINITY })
                .sum::<f64>()
        };
        let fitted = candidates
            .iter()
            .filter_map(|&q| Surface::fit(&u, &y, &w, q))
            .min_by(|a, b| score(&a.1).total_cmp(&score(&b.1)))
            .ok_or_else(|| {
                Error::Other(format!(
                    "{} of {} at h0 = {} mm: the design points do not determine a response surface (all on a line?)",
                    t.observable.name(),
                    t.material,
                    t.h0_mm
                ))
            })?;
        let (s, loo) = fitted;
        let n_min = have
            .iter()
            .map(|p| p.cells[j].unwrap().1)
            .min()
            .unwrap_or(1);
        let sd2 = sim_sd.map_or(0.0, |s| s * s);
        let finite: Vec<(f64, f64)> = loo
            .iter()
            .zip(&w)
            .filter(|(e, _)| e.is_finite())
            .map(|(e, w)| (*e, *w))
            .collect();
        let loo_ms = finite.iter().map(|(e, _)| e * e).sum::<f64>() / finite.len().max(1) as f64;
        // The scatter's share of a held-back point's error: its mean's variance over the n
        // packings, less the part every point shares (one packing's deviation at all the
        // points moves the whole surface, which follows it, so it leaves no held-back
        // residual): the own (interaction) variance / n, or SD²/n when the packings' shares
        // cannot be told apart.
        let own2 = match split {
            Some(sp) => sp.ss_own / sp.dof_own as f64,
            _ => sd2,
        };
        let scatter_ms =
            finite.iter().map(|(_, w)| own2 / w).sum::<f64>() / finite.len().max(1) as f64;
        let model_sd = (loo_ms - scatter_ms).max(0.0).sqrt();
        checks.push(SurrogateCheck {
            observable: t.observable,
            material: t.material.clone(),
            h0_mm: t.h0_mm,
            terms: s.coef.len(),
            loo_rms: loo_ms.sqrt(),
            model_sd,
            sim_sd,
        });
        base_var.push(t.sd * t.sd + sd2 / n_min as f64 + model_sd * model_sd);
        scatter_dof.push(eff_dof);
        replicates.push(n_min);
        surfaces.push(s);
    }
    let lik = Likelihood::new(
        targets,
        &points,
        runs,
        &checks,
        &base_var,
        &scatter_dof,
        &replicates,
    );
    // The grid posterior.
    let g = grid_cells(d);
    let total = g.pow(d as u32);
    let mut logp = vec![0.0; total];
    let mut u = vec![0.0; d];
    let mut r = vec![0.0; targets.len()];
    for (k, lp) in logp.iter_mut().enumerate() {
        unit_of_cell(k, g, d, &mut u);
        for ((rj, s), t) in r.iter_mut().zip(&surfaces).zip(targets) {
            *rj = s.at(&u) - t.value;
        }
        *lp = lik.log(&r);
    }
    let top = logp.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut mass: Vec<f64> = logp.iter().map(|l| (l - top).exp()).collect();
    let z: f64 = mass.iter().sum();
    mass.iter_mut().for_each(|m| *m /= z);
    // Moments in unit coordinates.
    let mut mean = vec![0.0; d];
    let mut cov = vec![vec![0.0; d]; d];
    for (k, &m) in mass.iter().enumerate() {
        unit_of_cell(k, g, d, &mut u);
        for i in 0..d {
            mean[i] += m * u[i];
        }
    }
    for (k, &m) in mass.iter().enumerate() {
        unit_of_cell(k, g, d, &mut u);
        for i in 0..d {
            for j in 0..d {
                cov[i][j] += m * (u[i] - mean[i]) * (u[j] - mean[j]);
            }
        }
    }
    let correlation: Vec<Vec<f64>> = (0..d)
        .map(|i| {
            (0..d)
                .map(|j| cov[i][j] / (cov[i][i] * cov[j][j]).sqrt().max(1e-300))
                .collect()
        })
        .collect();
    let mut marginals = Vec::new();
    let mut unit_mean_sd = Vec::new();
    for (i, pr) in priors.iter().enumerate() {
        let mut hist = vec![0.0; g];
        for (k, &m) in mass.iter().enumerate() {
            hist[(k / g.pow((d - 1 - i) as u32)) % g] += m;
        }
        let q = |p: f64| pr.from_unit(quantile(&hist, p));
        let (mut mv, mut m2) = (0.0, 0.0);
        for (c, &h) in hist.iter().enumerate() {
            let x = pr.from_unit((c as f64 + 0.5) / g as f64);
            mv += h * x;
            m2 += h * x * x;
        }
        marginals.push(Marginal {
            mean: mv,
            sd: (m2 - mv * mv).max(0.0).sqrt(),
            ci68: [q(0.158_655_25), q(0.841_344_75)],
            ci95: [q(0.025), q(0.975)],
        });
        unit_mean_sd.push((mean[i], cov[i][i].sqrt()));
    }
    // Likelihood weights of the design points from their own simulated means.
    let lw: Vec<f64> = points
        .iter()
        .map(|p| {
            let mut r = Vec::with_capacity(targets.len());
            let mut n = Vec::with_capacity(targets.len());
            for (j, t) in targets.iter().enumerate() {
                match p.cells[j] {
                    Some((m, k, _)) => {
                        r.push(m - t.value);
                        n.push(k);
                    }
                    None => return f64::NEG_INFINITY,
                }
            }
            lik.at_point(targets, &checks, &n).log(&r)
        })
        .collect();
    let lmax = lw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let wsum: f64 = lw.iter().map(|l| (l - lmax).exp()).sum();
    let samples = points
        .iter()
        .zip(&lw)
        .map(|(p, l)| (p.params.clone(), (l - lmax).exp() / wsum))
        .collect();
    // Fits at the posterior mean.
    let at_mean: Vec<f64> = unit_mean_sd.iter().map(|m| m.0).collect();
    let fits = targets
        .iter()
        .enumerate()
        .map(|(j, t)| {
            let curves = (0..d)
                .map(|i| {
                    (0..=50)
                        .map(|k| {
                            let mut v = at_mean.clone();
                            v[i] = k as f64 / 50.0;
                            (priors[i].from_unit(v[i]), surfaces[j].at(&v))
                        })
                        .collect()
                })
                .collect();
            Fit {
                target: t.clone(),
                at_mean: surfaces[j].at(&at_mean),
                band_sd: (base_var[j] - t.sd * t.sd).max(0.0).sqrt(),
                points: points
                    .iter()
                    .filter_map(|p| p.cells[j].map(|c| (p.params.clone(), c.0)))
                    .collect(),
                curves,
            }
        })
        .collect();
    let mut notes = Vec::new();
    // A ridge: the pair's joint 68% region is far smaller than the box its two marginal 68%
    // intervals span. For a Gaussian the ratio is 1.8 sqrt(1 - r²) (an ellipse of area
    // 2.30 pi s_i s_j against widths 2 s_i and 2 s_j), so 0.9 is |r| = 0.87; it also catches
    // a band the prior box cuts short, whose correlation stays lower.
    for i in 0..d {
        for j in i + 1..d {
            let r = correlation[i][j];
            let wi =
                priors[i].to_unit(marginals[i].ci68[1]) - priors[i].to_unit(marginals[i].ci68[0]);
            let wj =
                priors[j].to_unit(marginals[j].ci68[1]) - priors[j].to_unit(marginals[j].ci68[0]);
            let pair = pair_of(&mass, g, d, i, j);
            let area = hpd_cells(&pair, 0.6827) as f64 / (g * g) as f64;
            let ratio = area / (wi * wj).max(1e-300);
            if r.abs() > 0.9 || ratio < 0.9 {
                notes.push(format!(
                    "the data cannot tell {} and {} apart: the posterior is a ridge (correlation {r:.2}; its 68% region fills {:.0}% of the box of the two 68% intervals) along which {} {} as {} rises; only that combination is determined — add an observable or a drop height that moves them differently",
                    priors[i].name,
                    priors[j].name,
                    100.0 * ratio,
                    priors[j].name,
                    if r > 0.0 { "rises" } else { "falls" },
                    priors[i].name
                ));
            }
        }
    }
    for (i, pr) in priors.iter().enumerate() {
        let m = &marginals[i];
        let width = pr.to_unit(m.ci68[1]) - pr.to_unit(m.ci68[0]);
        if width > 0.5 {
            notes.push(format!(
                "{} is barely constrained by the data: its 68% interval covers {:.0}% of the prior box",
                pr.name,
                100.0 * width
            ));
        }
    }
    for c in &checks {
        let floor = c.sim_sd.unwrap_or(0.0);
        if c.model_sd > floor.max(1e-12) && c.model_sd > 0.5 * (c.loo_rms) && c.loo_rms > 0.0 {
            let sd = targets
                .iter()
                .find(|t| {
                    t.observable == c.observable
                        && t.material == c.material
                        && same(t.h0_mm, c.h0_mm)
                })
                .map_or(f64::NAN, |t| t.sd);
            if c.model_sd > 0.5 * sd {
                notes.push(format!(
                    "the surrogate of {} of {} at h0 = {} mm misses held-back simulations by {:.3} (RMS), more than the scatter between packings explains: its model error {:.3} is counted in the likelihood",
                    c.observable.name(),
                    c.material,
                    c.h0_mm,
                    c.loo_rms,
                    c.model_sd
                ));
            }
        }
    }
    if checks.iter().all(|c| c.sim_sd.is_none()) {
        notes.push("one run per design point: the scatter between packings is unknown and enters only through the surrogate's held-back error (give the sweep seeds = [1, 2] for replicates)".into());
    }
    Ok(Posterior {
        priors: priors.to_vec(),
        cells: g,
        mass,
        marginals,
        unit_mean_sd,
        correlation,
        samples,
        surrogates: checks,
        fits,
        notes,
        drops,
    })
}

/// The scatter between packings of one target split in two: a deviation per packing shared
/// by every design point, and each drop's own (the interaction of packing and point).
#[derive(Clone, Copy, Debug)]
struct PackingSplit {
    /// Sum of squares of the packings' shared deviations, and its degrees of freedom
    /// (packings − 1).
    ss_shared: f64,
    dof_shared: usize,
    /// Sum of squares of the drops' own deviations, and its degrees of freedom.
    ss_own: f64,
    dof_own: usize,
}

impl PackingSplit {
    /// Satterthwaite's degrees of freedom of the pooled scatter (the two sums together).
    fn dof(&self) -> f64 {
        let shared = if self.dof_shared > 0 {
            self.ss_shared.powi(2) / self.dof_shared as f64
        } else {
            0.0
        };
        (self.ss_shared + self.ss_own).powi(2)
            / (shared + self.ss_own.powi(2) / self.dof_own as f64).max(1e-300)
    }
}

/// (packing, value - `mean`) of each finite run of target `t` at design point `p`.
fn deviations<'a>(
    t: &'a Target,
    p: &'a Point,
    mean: f64,
    runs: &'a [Run],
) -> impl Iterator<Item = (usize, f64)> + 'a {
    runs.iter()
        .filter(move |r| {
            r.material == t.material
                && same(r.h0_mm, t.h0_mm)
                && r.params.iter().zip(&p.params).all(|(a, b)| same(*a, *b))
        })
        .map(move |r| (r.packing, r.value(t.observable) - mean))
        .filter(|(_, x)| x.is_finite())
}

/// Splits target `j`'s scatter between packings over the design points `have`: each
/// packing's mean deviation from the points' means (the shared part) and what is left (each
/// drop's own). None with fewer than two packings or nothing left for the own part.
fn packing_split(j: usize, t: &Target, have: &[&Point], runs: &[Run]) -> Option<PackingSplit> {
    let mut devs: Vec<(usize, f64)> = Vec::new();
    for p in have {
        let (m, n, _) = p.cells[j]?;
        if n < 2 {
            continue;
        }
        devs.extend(deviations(t, p, m, runs));
    }
    let mut packings: Vec<usize> = devs.iter().map(|d| d.0).collect();
    packings.sort_unstable();
    packings.dedup();
    let points = have
        .iter()
        .filter(|p| p.cells[j].is_some_and(|c| c.1 > 1))
        .count();
    let dof_total = devs.len().checked_sub(points)?;
    let dof_shared = packings.len().checked_sub(1)?;
    let dof_own = dof_total.checked_sub(dof_shared)?;
    if dof_shared == 0 || dof_own == 0 {
        return None;
    }
    let effect = |k: usize| {
        let v: Vec<f64> = devs.iter().filter(|d| d.0 == k).map(|d| d.1).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let effects: Vec<(usize, f64)> = packings.iter().map(|&k| (k, effect(k))).collect();
    let total: f64 = devs.iter().map(|d| d.1 * d.1).sum();
    let ss_own: f64 = devs
        .iter()
        .map(|d| (d.1 - effects.iter().find(|e| e.0 == d.0).map_or(0.0, |e| e.1)).powi(2))
        .sum();
    Some(PackingSplit {
        ss_shared: (total - ss_own).max(0.0),
        dof_shared,
        ss_own,
        dof_own,
    })
}

/// The likelihood of the measured targets given the surrogates' predictions: a multivariate
/// Student-t over the targets (docs/validation.md, "The likelihood").
///
/// The residual of target j (surrogate minus measured value) has three parts:
/// - the measured sample's own: its SD as given (`Target::sd`: the measurement's noise and,
///   for one measured sample, its own packing's deviation, which the SD is to include);
/// - the design's: the surrogate is fitted to means over the same n prepared packings at
///   every design point, so it carries their mean deviation, variance s²/n (s the pooled
///   scatter between packings); a new packing (the measured one) therefore differs from the
///   surrogate by sqrt(s² (1 + 1/n) + SD_noise²) when its SD holds s;
/// - the surrogate's model error (its leave-one-out excess), independent per target.
///
/// One packing dropped from several heights (or observed as h_f and packing fraction in one
/// drop) deviates alike at all of them, so the packing parts are correlated between targets
/// of one material: the correlation `corr` is estimated from the design's replicates
/// (deviations of each packing from its design point's mean, pooled over the points). It
/// applies to the design's mean deviation (the same packings everywhere) and to the measured
/// sample's packing part, taken as min(SD, s) of its SD (targets of one material are taken as
/// measured on one sample, as a sweep drops one packing from every height).
///
/// The scatter s² is an estimate with `dof` degrees of freedom (the replicates' n − 1 summed
/// over the design points, or fewer where a part of the scatter is a deviation per packing
/// shared by every point: [`PackingSplit::dof`]); marginalising it gives a Student-t. The estimated part is only a
/// share of each target's variance, so the t's degrees of freedom are Satterthwaite's for the
/// variance with the smallest (the measured noise and the model error counted as known).
struct Likelihood {
    /// Inverse of the covariance of the residuals (targets × targets, row-major).
    inverse: Vec<f64>,
    /// The t's degrees of freedom (infinite: Gaussian).
    dof: f64,
    /// Correlation of the packing deviations between targets.
    corr: Vec<Vec<f64>>,
    /// The packing part of each measured SD.
    measured: Vec<f64>,
}

/// The inverse of the covariance `cov` (n × n, row-major); should rounding defeat its
/// positive definiteness (a sum of positive semidefinite parts with a positive diagonal), the
/// targets are taken as independent, variances `diag`.
fn invert(cov: &[f64], diag: &[f64]) -> Vec<f64> {
    let nt = diag.len();
    let cols: Option<Vec<Vec<f64>>> = (0..nt)
        .map(|k| {
            let e: Vec<f64> = (0..nt).map(|j| (j == k) as u8 as f64).collect();
            cholesky_solve(cov, &e, nt)
        })
        .collect();
    let mut inv = vec![0.0; nt * nt];
    match cols {
        Some(cols) => {
            for (k, c) in cols.iter().enumerate() {
                for j in 0..nt {
                    inv[j * nt + k] = c[j];
                }
            }
        }
        None => {
            for j in 0..nt {
                inv[j * nt + j] = 1.0 / diag[j];
            }
        }
    }
    inv
}

impl Likelihood {
    #[allow(clippy::too_many_arguments)]
    fn new(
        targets: &[Target],
        points: &[Point],
        runs: &[Run],
        checks: &[SurrogateCheck],
        base_var: &[f64],
        scatter_dof: &[f64],
        replicates: &[usize],
    ) -> Likelihood {
        let nt = targets.len();
        let corr = packing_correlation(targets, points, runs);
        let mut cov = vec![0.0; nt * nt];
        let design: Vec<f64> = (0..nt)
            .map(|j| checks[j].sim_sd.unwrap_or(0.0) / (replicates[j].max(1) as f64).sqrt())
            .collect();
        let measured: Vec<f64> = (0..nt)
            .map(|j| checks[j].sim_sd.unwrap_or(0.0).min(targets[j].sd))
            .collect();
        for j in 0..nt {
            for k in 0..nt {
                cov[j * nt + k] = if j == k {
                    base_var[j]
                } else {
                    corr[j][k] * (design[j] * design[k] + measured[j] * measured[k])
                };
            }
        }
        let inverse = invert(&cov, base_var);
        // Satterthwaite: the estimated part e of the variance v has dof nu, so v has
        // v² / (e² / nu); the t takes the fewest over the targets.
        let dof = (0..nt)
            .filter(|&j| scatter_dof[j] > 0.0)
            .map(|j| {
                let e = design[j].powi(2) + measured[j].powi(2);
                base_var[j].powi(2) / (e * e / scatter_dof[j]).max(1e-300)
            })
            .fold(f64::INFINITY, f64::min);
        Likelihood {
            inverse,
            dof,
            corr,
            measured,
        }
    }

    /// The same likelihood for a design point's own simulated means, `n[j]` runs each (no
    /// surrogate, so no model error): posterior.json's sample weights.
    fn at_point(&self, targets: &[Target], checks: &[SurrogateCheck], n: &[usize]) -> Likelihood {
        let nt = targets.len();
        let design: Vec<f64> = (0..nt)
            .map(|j| checks[j].sim_sd.unwrap_or(0.0) / (n[j].max(1) as f64).sqrt())
            .collect();
        let diag: Vec<f64> = (0..nt)
            .map(|j| targets[j].sd.powi(2) + design[j].powi(2))
            .collect();
        let mut cov = vec![0.0; nt * nt];
        for j in 0..nt {
            for k in 0..nt {
                cov[j * nt + k] = if j == k {
                    diag[j]
                } else {
                    self.corr[j][k] * (design[j] * design[k] + self.measured[j] * self.measured[k])
                };
            }
        }
        Likelihood {
            inverse: invert(&cov, &diag),
            dof: self.dof,
            corr: self.corr.clone(),
            measured: self.measured.clone(),
        }
    }

    /// Log-likelihood (up to a constant) of the residuals `r`.
    fn log(&self, r: &[f64]) -> f64 {
        let nt = r.len();
        let mut q = 0.0;
        for j in 0..nt {
            for k in 0..nt {
                q += r[j] * self.inverse[j * nt + k] * r[k];
            }
        }
        if self.dof.is_finite() {
            -0.5 * (self.dof + nt as f64) * (q / self.dof).ln_1p()
        } else {
            -0.5 * q
        }
    }
}

fn identity(n: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|j| (0..n).map(|k| (j == k) as u8 as f64).collect())
        .collect()
}

/// The correlation between targets of the deviations of one packing from its design point's
/// mean (targets of one material; pooled over the design points with replicates at both):
/// sum d_j d_k / sqrt(sum d_j² sum d_k²). Pairs with fewer than 3 packings' deviations in
/// common, or of different materials, are uncorrelated; if the pairwise estimates do not
/// make a positive definite matrix, they are shrunk toward zero until they do.
fn packing_correlation(targets: &[Target], points: &[Point], runs: &[Run]) -> Vec<Vec<f64>> {
    let nt = targets.len();
    // Per target and design point: (packing, deviation from the point's mean).
    let dev: Vec<Vec<Vec<(usize, f64)>>> = targets
        .iter()
        .enumerate()
        .map(|(j, t)| {
            points
                .iter()
                .map(|p| {
                    let Some((m, n, _)) = p.cells[j] else {
                        return Vec::new();
                    };
                    if n < 2 {
                        return Vec::new();
                    }
                    deviations(t, p, m, runs).collect()
                })
                .collect()
        })
        .collect();
    let mut corr = identity(nt);
    for j in 0..nt {
        for k in j + 1..nt {
            if targets[j].material != targets[k].material {
                continue;
            }
            let (mut sxy, mut sxx, mut syy, mut pairs) = (0.0, 0.0, 0.0, 0usize);
            for (a, b) in dev[j].iter().zip(&dev[k]) {
                for &(pa, x) in a {
                    if let Some(&(_, y)) = b.iter().find(|(pb, _)| *pb == pa) {
                        sxy += x * y;
                        sxx += x * x;
                        syy += y * y;
                        pairs += 1;
                    }
                }
            }
            if pairs >= 3 && sxx > 0.0 && syy > 0.0 {
                let r = sxy / (sxx * syy).sqrt();
                corr[j][k] = r;
                corr[k][j] = r;
            }
        }
    }
    let flat = |c: &[Vec<f64>]| c.concat();
    let e = vec![1.0; nt];
    for _ in 0..50 {
        if cholesky_solve(&flat(&corr), &e, nt).is_some() {
            break;
        }
        for (j, row) in corr.iter_mut().enumerate() {
            for (k, c) in row.iter_mut().enumerate() {
                if j != k {
                    *c *= 0.9;
                }
            }
        }
    }
    corr
}

/// The 2-D marginal of parameters `i` < `j` from grid masses: `g × g`, `i` slowest.
fn pair_of(mass: &[f64], g: usize, d: usize, i: usize, j: usize) -> Vec<f64> {
    let mut out = vec![0.0; g * g];
    for (k, &m) in mass.iter().enumerate() {
        let ci = (k / g.pow((d - 1 - i) as u32)) % g;
        let cj = (k / g.pow((d - 1 - j) as u32)) % g;
        out[ci * g + cj] += m;
    }
    out
}

/// Cells in the highest-density region holding `level` of `mass`.
fn hpd_cells(mass: &[f64], level: f64) -> usize {
    let mut m = mass.to_vec();
    m.sort_by(|a, b| b.total_cmp(a));
    let mut acc = 0.0;
    let mut n = 0;
    for x in m {
        if acc >= level {
            break;
        }
        acc += x;
        n += 1;
    }
    n
}

/// The unit coordinates of grid cell `k` (its centre).
fn unit_of_cell(k: usize, g: usize, d: usize, u: &mut [f64]) {
    let mut r = k;
    for i in (0..d).rev() {
        u[i] = ((r % g) as f64 + 0.5) / g as f64;
        r /= g;
    }
}

/// The `p` quantile, in unit coordinates, of a histogram over `[0, 1]` (linear within a cell).
fn quantile(hist: &[f64], p: f64) -> f64 {
    let g = hist.len() as f64;
    let mut acc = 0.0;
    for (c, &h) in hist.iter().enumerate() {
        if acc + h >= p && h > 0.0 {
            return (c as f64 + (p - acc) / h) / g;
        }
        acc += h;
    }
    1.0
}

impl Posterior {
    /// Whether the highest-posterior-density region of credibility `level` holds the point
    /// `values` (in the priors' order).
    pub fn region_contains(&self, values: &[f64], level: f64) -> bool {
        let d = self.priors.len();
        let g = self.cells;
        let mut k = 0usize;
        for (pr, &x) in self.priors.iter().zip(values) {
            let c = ((pr.to_unit(x) * g as f64).floor() as isize).clamp(0, g as isize - 1);
            k = k * g + c as usize;
        }
        let _ = d;
        let here = self.mass[k];
        // The region is every cell at least as dense as its threshold.
        let above: f64 = self.mass.iter().filter(|&&m| m > here).sum();
        above < level
    }

    /// Draws `n` new design points (values): importance resampling of the grid posterior,
    /// with every fourth point from the Halton sequence over the box (from index `halton_from`)
    /// instead; `seed` makes it reproducible. Points closer than half a cell to `existing` or
    /// to each other are drawn again.
    pub fn next_design(
        &self,
        n: usize,
        seed: u64,
        halton_from: usize,
        existing: &[Vec<f64>],
    ) -> (Vec<Vec<f64>>, usize) {
        let d = self.priors.len();
        let g = self.cells;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut cdf = Vec::with_capacity(self.mass.len());
        let mut acc = 0.0;
        for &m in &self.mass {
            acc += m;
            cdf.push(acc);
        }
        let to_unit = |p: &[f64]| -> Vec<f64> {
            self.priors
                .iter()
                .zip(p)
                .map(|(pr, &x)| pr.to_unit(x))
                .collect()
        };
        let mut taken: Vec<Vec<f64>> = existing.iter().map(|p| to_unit(p)).collect();
        let mut out = Vec::new();
        let mut h = halton_from;
        let mut u = vec![0.0; d];
        let mut tries = 0;
        while out.len() < n && tries < 100 * n + 100 {
            tries += 1;
            let cand: Vec<f64> = if out.len() % 4 == 3 {
                h += 1;
                halton_point(h - 1, d)
            } else {
                let r: f64 = rng.random::<f64>() * acc;
                let k = cdf.partition_point(|&c| c < r).min(self.mass.len() - 1);
                unit_of_cell(k, g, d, &mut u);
                u.iter()
                    .map(|&c| (c + (rng.random::<f64>() - 0.5) / g as f64).clamp(0.0, 1.0))
                    .collect()
            };
            let close = taken.iter().any(|t| {
                t.iter()
                    .zip(&cand)
                    .all(|(a, b)| (a - b).abs() < 0.5 / g as f64)
            });
            if close {
                continue;
            }
            let v: Vec<f64> = self
                .priors
                .iter()
                .zip(&cand)
                .map(|(pr, &c)| round_sig(pr.from_unit(c), 4))
                .collect();
            // Rounded to four digits, two points may coincide (or a beta come back alone).
            let clash = |p: &Vec<f64>| p.iter().zip(&v).any(|(a, b)| a == b);
            if existing
                .iter()
                .chain(&out)
                .any(|p| if d == 1 { clash(p) } else { p == &v })
            {
                continue;
            }
            taken.push(cand.clone());
            out.push(v);
        }
        (out, h)
    }

    /// Whether this posterior moved by less than the convergence rule from `prev`.
    pub fn settled_since(&self, prev: &Posterior) -> bool {
        settled(&self.unit_mean_sd, &prev.unit_mean_sd)
    }

    /// The posterior.json contents, with `drops` and `converged`.
    pub fn file(&self, drops: usize, converged: bool) -> PosteriorFile {
        PosteriorFile {
            parameters: self
                .priors
                .iter()
                .zip(&self.marginals)
                .map(|(p, m)| (p.name.clone(), m.clone()))
                .collect(),
            correlation: self.correlation.clone(),
            samples: self
                .samples
                .iter()
                .map(|(v, w)| {
                    let mut m: BTreeMap<String, f64> = self
                        .priors
                        .iter()
                        .zip(v)
                        .map(|(p, x)| (p.name.clone(), *x))
                        .collect();
                    m.insert("weight".into(), *w);
                    m
                })
                .collect(),
            drops,
            converged,
        }
    }

    /// The 2-D marginal of parameters `i` < `j` on the grid: `g × g` masses, `i` slowest.
    pub fn pair(&self, i: usize, j: usize) -> Vec<f64> {
        pair_of(&self.mass, self.cells, self.priors.len(), i, j)
    }

    /// Fraction of the prior box in the highest-density region of credibility `level`.
    pub fn region_fraction(&self, level: f64) -> f64 {
        hpd_cells(&self.mass, level) as f64 / self.mass.len() as f64
    }

    /// The 1-D marginal of parameter `i` on the grid.
    pub fn marginal_hist(&self, i: usize) -> Vec<f64> {
        let d = self.priors.len();
        let g = self.cells;
        let mut out = vec![0.0; g];
        for (k, &m) in self.mass.iter().enumerate() {
            out[(k / g.pow((d - 1 - i) as u32)) % g] += m;
        }
        out
    }
}

/// `x` to `digits` significant digits (through a string, so 0.0013 is the literal 0.0013).
pub fn round_sig(x: f64, digits: usize) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.*e}", digits.saturating_sub(1))
        .parse()
        .unwrap_or(x)
}

/// Settings of a sequential calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SequentialOptions {
    /// Most drops in all.
    pub budget: usize,
    /// Drops per design point (heights × replicates × samples).
    pub drops_per_point: usize,
    /// Design points of the first round.
    pub first_round: usize,
    /// Design points of each later round.
    pub per_round: usize,
    /// Seed of the resampling.
    pub seed: u64,
}

impl SequentialOptions {
    /// The defaults for `d` parameters: a first round of 1 + d + d(d+1)/2 + 3 Halton points
    /// (a quadratic surface has 1 + d + d(d+1)/2 terms; three more give its leave-one-out
    /// check something to check: 9 points for two parameters), then 2 d per round.
    pub fn for_parameters(d: usize, budget: usize, drops_per_point: usize) -> Self {
        SequentialOptions {
            budget,
            drops_per_point: drops_per_point.max(1),
            first_round: terms(d, true) + 3,
            per_round: 2 * d,
            seed: 29,
        }
    }
}

/// One round's record (kept in the calibration's state file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeqRound {
    /// Design points simulated in all after it.
    pub points: usize,
    /// Drops done after it.
    pub drops: usize,
    /// Posterior mean per parameter after it.
    pub mean: Vec<f64>,
    /// Posterior SD per parameter after it.
    pub sd: Vec<f64>,
    /// Posterior mean and SD per parameter in unit coordinates (the convergence rule's).
    pub unit_mean_sd: Vec<(f64, f64)>,
    /// The design points (values) added for the next round.
    pub added: Vec<Vec<f64>>,
    /// Why it stopped after this round (None: it went on).
    pub stopped: Option<String>,
}

/// The state of a sequential calibration: every design point so far and the rounds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SeqState {
    /// Every design point, in the order simulated (the sweep's beta order).
    pub points: Vec<Vec<f64>>,
    /// Index of the next Halton point.
    pub halton_next: usize,
    /// The rounds finished.
    pub rounds: Vec<SeqRound>,
}

/// Whether posterior moments `a` moved by less than the convergence rule from `b`: every
/// mean by less than 0.2 posterior SD, every SD by less than 20%.
fn settled(a: &[(f64, f64)], b: &[(f64, f64)]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(a, b)| (a.0 - b.0).abs() <= 0.2 * a.1 && (a.1 - b.1).abs() <= 0.2 * a.1)
}

/// The drops of a sequential calibration: every run of the design points given (finished ones
/// kept).
pub type Simulate<'a> = dyn FnMut(&[Vec<f64>]) -> Result<Vec<Run>> + 'a;

/// Runs the sequential design from `state` (empty to start): `simulate(points)` returns every
/// run of every point so far (finished ones kept, so a resumed calibration repeats nothing);
/// `save` hears the state whenever it changes. Returns the last posterior and whether it
/// converged.
pub fn sequential(
    priors: &[Prior],
    targets: &[Target],
    opts: SequentialOptions,
    state: &mut SeqState,
    simulate: &mut Simulate<'_>,
    save: &mut dyn FnMut(&SeqState) -> Result<()>,
) -> Result<(Posterior, bool)> {
    let d = priors.len();
    let most_points = opts.budget / opts.drops_per_point;
    if state.points.is_empty() {
        let n = opts.first_round.min(most_points);
        if n < terms(d, false) + 1 {
            return Err(Error::Other(format!(
                "budget {} drops gives {n} design point(s) at {} drops each; {} parameter(s) need at least {} (allowed: --budget >= {})",
                opts.budget,
                opts.drops_per_point,
                d,
                terms(d, false) + 1,
                (terms(d, false) + 1) * opts.drops_per_point
            )));
        }
        state.points = (0..n)
            .map(|k| {
                priors
                    .iter()
                    .zip(halton_point(k, d))
                    .map(|(p, u)| round_sig(p.from_unit(u), 4))
                    .collect()
            })
            .collect();
        state.halton_next = n;
        save(state)?;
    }
    loop {
        let runs = simulate(&state.points)?;
        let post = posterior(priors, targets, &runs)?;
        let drops = runs.len();
        // A resumed calibration repeats its last round's posterior: one record of it.
        if state
            .rounds
            .last()
            .is_some_and(|r| r.points == state.points.len())
        {
            state.rounds.pop();
        }
        let done = state
            .rounds
            .last()
            .is_some_and(|r| settled(&post.unit_mean_sd, &r.unit_mean_sd));
        let room = most_points.saturating_sub(state.points.len());
        let stopped = if done {
            Some("converged: the posterior moved by less than 0.2 SD (and its SD by less than 20%) in the last round".to_string())
        } else if room == 0 {
            Some(format!(
                "budget spent: {drops} drops (budget {})",
                opts.budget
            ))
        } else {
            None
        };
        let mut round = SeqRound {
            points: state.points.len(),
            drops,
            mean: post.marginals.iter().map(|m| m.mean).collect(),
            sd: post.marginals.iter().map(|m| m.sd).collect(),
            unit_mean_sd: post.unit_mean_sd.clone(),
            added: Vec::new(),
            stopped: stopped.clone(),
        };
        if stopped.is_some() {
            state.rounds.push(round);
            save(state)?;
            return Ok((post, done));
        }
        let n = opts.per_round.min(room);
        let seed = opts.seed ^ (state.rounds.len() as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let (new, h) = post.next_design(n, seed, state.halton_next, &state.points);
        state.halton_next = h;
        round.added = new.clone();
        state.rounds.push(round);
        state.points.extend(new);
        save(state)?;
    }
}

/// The optional observables of a measured file besides h_f: each value needs its SD.
#[derive(serde::Deserialize)]
struct ExtraLine {
    material: String,
    #[serde(default, deserialize_with = "crate::io::table::opt_num::deserialize")]
    h0_mm: Option<f64>,
    #[serde(default, deserialize_with = "crate::io::table::opt_num::deserialize")]
    h_f_surface_mm: Option<f64>,
    #[serde(default, deserialize_with = "crate::io::table::opt_num::deserialize")]
    h_f_surface_sd_mm: Option<f64>,
    #[serde(default, deserialize_with = "crate::io::table::opt_num::deserialize")]
    packing_fraction: Option<f64>,
    #[serde(default, deserialize_with = "crate::io::table::opt_num::deserialize")]
    packing_fraction_sd: Option<f64>,
}

/// The targets of a measured file: h_f per row (as the one-beta calibration reads it), and the
/// surface-rule height and packing fraction where a row gives them, each with its SD.
pub fn read_targets(path: &std::path::Path) -> Result<Vec<Target>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Other(format!("cannot read {}: {e}", path.display())))?;
    let source = path.display().to_string();
    let mut targets: Vec<Target> = crate::io::results::parse_measured_str(&text, &source)?
        .into_iter()
        .map(|m| Target {
            observable: Observable::HF,
            material: m.material,
            h0_mm: m.h0_mm,
            value: m.h_f_mm,
            sd: m.sd_mm,
        })
        .collect();
    let t = crate::io::table::parse::<ExtraLine>(&text)
        .map_err(|e| Error::Other(e.colon_style(&source)))?;
    for (n, l) in t.rows {
        let material = if l.material == "aluminum" {
            "aluminium".to_string()
        } else {
            l.material.clone()
        };
        let h0 = l.h0_mm.unwrap_or(f64::NAN);
        for (obs, v, sd, col) in [
            (
                Observable::HFSurface,
                l.h_f_surface_mm,
                l.h_f_surface_sd_mm,
                "h_f_surface_sd_mm",
            ),
            (
                Observable::PackingFraction,
                l.packing_fraction,
                l.packing_fraction_sd,
                "packing_fraction_sd",
            ),
        ] {
            match (v, sd) {
                (None, None) => {}
                (Some(v), Some(sd)) if sd > 0.0 && sd.is_finite() && v.is_finite() => {
                    targets.push(Target {
                        observable: obs,
                        material: material.clone(),
                        h0_mm: h0,
                        value: v,
                        sd,
                    })
                }
                (Some(_), None) => return Err(Error::Other(format!(
                    "{source}:{n}: {col}: empty: the measured {} has no SD (allowed: an SD > 0 beside every measured value)",
                    obs.name()
                ))),
                (None, Some(_)) => return Err(Error::Other(format!(
                    "{source}:{n}: {}: empty, but {col} is given (allowed: both or neither)",
                    obs.name()
                ))),
                (Some(_), Some(sd)) => return Err(Error::Other(format!(
                    "{source}:{n}: {col}: {sd} is out of range (allowed: > 0)"
                ))),
            }
        }
    }
    Ok(targets)
}

/// The runs of sweep `sw` from its `rows` (results.csv), each at its design point: the
/// case's beta, friction and rolling friction, in the priors' order.
///
/// # Errors
/// A calibrated parameter the sweep does not set (friction without `frictions`, ...).
pub fn runs_from_sweep(
    priors: &[Prior],
    sw: &crate::io::sweep::SweepFile,
    rows: &[crate::io::results::ResultRow],
) -> Result<Vec<Run>> {
    for p in priors {
        let given = match p.name.as_str() {
            "friction" => sw.frictions.is_some(),
            "rolling_friction" => sw.rolling_frictions.is_some(),
            _ => true,
        };
        if !given {
            return Err(Error::Other(format!(
                "the sweep {} does not set {} (give it {}s = [...], one per beta)",
                sw.name, p.name, p.name
            )));
        }
    }
    let cases: std::collections::HashMap<String, crate::io::sweep::SweepCase> = sw
        .cases()
        .into_iter()
        .map(|c| (c.name.clone(), c))
        .collect();
    Ok(rows
        .iter()
        .filter_map(|r| {
            let c = cases.get(&r.test)?;
            let params = priors
                .iter()
                .map(|p| match p.name.as_str() {
                    "friction" => c.friction,
                    "rolling_friction" => c.rolling_friction,
                    _ => Some(c.beta),
                })
                .collect::<Option<Vec<f64>>>()?;
            Some(Run::from_row(params, r))
        })
        .collect())
}
